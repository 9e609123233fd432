// The subject a take is repaired with when none is given (see calibrate/subject_for_take.h).
#include "kinrepair/calibrate/subject_for_take.h"

#include <fmt/format.h>

#include "kinrepair/calibrate/from_markers.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/error.h"
#include "kinrepair/templates/builtin.h"

namespace kinrepair {

SubjectChoice choose_subject(const MarkerTake& take, const SubjectChoiceOptions& options, const std::string& take_path) {
  SubjectChoice choice;
  if (!options.subject_path.empty()) {
    choice.subject = read_subject(options.subject_path);
    choice.source = SubjectSource::kFile;
    choice.how = "subject " + options.subject_path;
    return choice;
  }
  std::string reasons;
  if (!options.force_auto || !options.template_name.empty()) {
    std::vector<std::string> names;
    if (!options.template_name.empty()) {
      names.push_back(options.template_name);
    } else {
      for (const auto& fit : rank_templates(take)) names.push_back(fit.name);
    }
    for (const auto& name : names) {
      const Subject tmpl = load_template(name);
      MatchOptions mo;
      mo.allow_missing = true;
      const MarkerMatch match = match_markers(tmpl.layout, take, mo);
      const int found = tmpl.layout.num_markers() - static_cast<int>(match.missing.size());
      MarkerCalibrateOptions co;
      if (found < co.min_matched_fraction * tmpl.layout.num_markers() && options.template_name.empty()) {
        reasons += fmt::format(", {} {} of {}", name, found, tmpl.layout.num_markers());
        continue;
      }
      co.solve.num_threads = options.num_threads;
      TemplateCalibration cal = calibrate_from_markers(take, tmpl, co);
      choice.subject = std::move(cal.subject);
      choice.source = SubjectSource::kTemplate;
      choice.how = fmt::format("calibrated from the take with the built-in template {} (marker RMS {:.1f} mm over {} frames)",
                               name, 1e3 * cal.report.rms, cal.report.frames.size());
      return choice;
    }
    if (!options.allow_auto)
      throw Error(fmt::format("{}: no subject given and no built-in template matches the take's labels ({})", take_path,
                              reasons.empty() ? "none" : reasons.substr(2)));
  }
  AutoSubjectOptions ao = options.auto_options;
  if (ao.name.empty() || ao.name == "auto") ao.name = "auto";
  AutoSubject found;
  try {
    found = build_auto_subject(take, ao);
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", take_path, e.what()));
  }
  choice.subject = std::move(found.subject);
  choice.source = SubjectSource::kAutomatic;
  choice.how = fmt::format("automatic subject from the take: {} segments, {} markers, rigid-model RMS {:.1f} mm{}",
                           found.report.segments.size(), choice.subject.layout.num_markers(),
                           1e3 * found.report.marker_rms,
                           options.force_auto ? std::string(" (asked for)")
                                              : fmt::format(" (no built-in template fits its labels: {})",
                                                            reasons.empty() ? "none" : reasons.substr(2)));
  choice.auto_report = std::move(found.report);
  return choice;
}

}  // namespace kinrepair
