// The repair's --max-gap as people write it, for the CLI and the Python module alike.
#pragma once
#include <string>

#include "kinrepair/repair/repair.h"

namespace kinrepair {

// "120" (frames) or "0.5s" (seconds) into options.max_gap_frames or options.max_gap_s; "" leaves both.
// Throws kinrepair::Error for anything else (not a number, not above 0, a fraction of a frame).
void parse_max_gap(const std::string& text, RepairOptions& options);

}  // namespace kinrepair
