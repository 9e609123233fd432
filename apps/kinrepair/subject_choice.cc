// The subject of solve and eval when the user names none (commands.h).
#include "commands.h"
#include "kinrepair/calibrate/subject_for_take.h"
#include "kinrepair/calibrate/template.h"

namespace kinrepair::cli {

Subject subject_for_command(const std::string& subject_path, const std::string& template_name, bool force_auto,
                            const MarkerTake& take, const std::string& take_path, int threads, std::string* how) {
  if (!subject_path.empty()) {
    if (how) *how = subject_path;
    return read_subject(subject_path);
  }
  if (!template_name.empty()) {
    if (how) *how = "template:" + template_name;
    return load_template(template_name);
  }
  SubjectChoiceOptions so;
  so.force_auto = force_auto;
  so.num_threads = threads;
  SubjectChoice choice = choose_subject(take, so, take_path);
  note(choice.how);
  if (how) *how = choice.how;
  return std::move(choice.subject);
}

void add_clean_take_subject_options(CLI::App& sub, std::string& subject, std::string& template_name,
                                    bool& auto_subject) {
  auto* subj = sub.add_option("--subject", subject, "Subject JSON of the take (kinrepair calibrate)");
  auto* tmpl = sub.add_option("--template", template_name, "Built-in template instead, e.g. cmu41 (bare)");
  auto* autos = sub.add_flag("--auto-subject", auto_subject,
                             "The automatic subject built from the clean take, even when a template fits");
  subj->excludes(tmpl);
  autos->excludes(subj);
  autos->excludes(tmpl);
}

}  // namespace kinrepair::cli
