// The repair's report JSON ("kinrepair-repair-report", version 1; docs/repair.md "The report JSON"):
// every interval, the gaps left, the summary figures (RepairSummary) and the settings. As text, so that
// the library's public headers need no JSON library.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "kinrepair/core/marker_take.h"
#include "kinrepair/core/setting.h"
#include "kinrepair/repair/repair.h"
#include "kinrepair/repair/subject_fit.h"

namespace kinrepair {

// What the report says beside the result: the files, and how the subject was chosen.
struct RepairReportContext {
  std::string input_path, output_path;
  std::string subject;                    // how the subject was chosen ("subject"); empty: not said
  std::optional<SubjectFit> subject_fit;  // the subject's fit to the take ("summary"."subject_fit")
  std::string decisions_path;             // the decisions file applied ("settings"."decisions_file"); empty: none
};

// The settings a repair ran with, in the report's order: detection, fill, passes and controls, then
// "reference" (its name); the reference's own settings are RepairResult::reference_settings.
std::vector<Setting> repair_settings(const RepairOptions& options, const RepairResult& result);
// The report's "settings" object alone, as JSON text (the HTML report shows it): repair_settings and,
// under "robust", the reference's own.
std::string repair_settings_json(const RepairOptions& options, const RepairResult& result);

// The report of `result`, a repair of `input` with `options`; JSON text indented by `indent` spaces
// (-1: one line), no newline at the end. Text of the input that is not UTF-8 is written as \xNN.
std::string repair_report_json(const RepairResult& result, const MarkerTake& input, const RepairOptions& options,
                               const RepairReportContext& context, int indent = 1);

}  // namespace kinrepair
