// A person's decisions on a repair's intervals, as a file (docs/repair.md "The decisions file"):
//
//   {"format": "kinrepair-decisions", "version": 1, "input": "take.c3d", "frames": 2751, "markers": 41,
//    "decisions": [{"marker": "LKNE", "first": 10, "last": 40, "decision": "reject"}, ...]}
//
// The HTML report's "Save decisions" writes it; `kinrepair repair --decisions FILE` applies it
// (RepairOptions::decisions). "input", "frames" and "markers" say which take the decisions were made on
// (as the repair's report JSON gives them); frames and markers, when present, must match the take.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "kinrepair/core/marker_take.h"
#include "kinrepair/repair/repair.h"

namespace kinrepair {

struct DecisionsFile {
  std::string input;           // the take's path as the repair's report named it ("" when absent)
  std::optional<int> frames;   // the take's frames and markers, when the file says them
  std::optional<int> markers;
  std::vector<IntervalDecision> decisions;
};

// Parses the file's text; throws FileError naming `path`, the place (byte offset of a JSON syntax error,
// else the JSON pointer) and the problem. Unknown keys are errors too (a misspelt "decision" must not
// pass unnoticed), as are two decisions that disagree on one interval.
DecisionsFile parse_decisions(std::string_view text, const std::string& path);
DecisionsFile read_decisions(const std::filesystem::path& path);
// The file's text (2-space indented JSON, a newline at the end); parse_decisions reads it back.
std::string format_decisions(const DecisionsFile& file);
// Throws Error naming `path` when the file's frames or markers (where present) are not the take's.
void check_decisions_fit(const DecisionsFile& file, const MarkerTake& take, const std::string& path);

}  // namespace kinrepair
