// Which subject a take is solved and repaired with when the user names none: the choice every command
// (repair, solve, eval) makes the same way.
//
// In order: the subject file given; else the named built-in template, calibrated to the take; else the
// best-ranked built-in template (rank_templates) that has at least MarkerCalibrateOptions::
// min_matched_fraction of its markers in the take, calibrated to it; else, for any other marker set, the
// automatic subject built from the take itself (build_auto_subject). `how` says which, in one line.
#pragma once

#include <optional>
#include <string>

#include "kinrepair/calibrate/auto_subject.h"
#include "kinrepair/core/marker_take.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

struct SubjectChoiceOptions {
  std::string subject_path;   // a kinrepair-subject file; wins over everything else
  std::string template_name;  // a built-in template to calibrate; wins over the ranking
  // Skip the templates: always the automatic subject (no effect with subject_path or template_name).
  bool force_auto = false;
  // When no template fits: the automatic subject (true) or an Error saying that none fits (false).
  bool allow_auto = true;
  int num_threads = 0;  // the template calibration's solves
  AutoSubjectOptions auto_options;
};

enum class SubjectSource { kFile, kTemplate, kAutomatic };

struct SubjectChoice {
  Subject subject;
  SubjectSource source = SubjectSource::kFile;
  // "subject 135.json", "calibrated from the take with the built-in template cmu41 (marker RMS 8.7 mm over
  // 40 frames)", "automatic subject from the take: 17 segments, rigid-model RMS 3.4 mm (no built-in
  // template fits its labels: cmu41 3 of 41, ...)".
  std::string how;
  std::optional<AutoSubjectReport> auto_report;  // for the automatic subject
};

// Throws FileError for an unreadable subject file, kinrepair::Error for an unknown template, a take the
// named template cannot calibrate, no fitting template with allow_auto false, or a take with no usable
// structure for the automatic subject (`take_path` names the take in the messages).
SubjectChoice choose_subject(const MarkerTake& take, const SubjectChoiceOptions& options, const std::string& take_path);

}  // namespace kinrepair
