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

}  // namespace kinrepair::cli
