#include "kinrepair/repair/max_gap.h"

#include <cmath>
#include <exception>

#include "kinrepair/core/error.h"

namespace kinrepair {

void parse_max_gap(const std::string& text, RepairOptions& options) {
  if (text.empty()) return;
  const bool seconds = text.back() == 's';
  const std::string number = seconds ? text.substr(0, text.size() - 1) : text;
  std::size_t used = 0;
  double v = -1;
  try {
    v = std::stod(number, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != number.size() || !(v > 0) || !std::isfinite(v) || (!seconds && v != std::floor(v)) || v > 1e9)
    throw Error("repair: --max-gap takes a number of frames (120) or of seconds (0.5s), greater than 0; got \"" +
                text + "\"");
  if (seconds) options.max_gap_s = v;
  else options.max_gap_frames = static_cast<int>(v);
}

}  // namespace kinrepair
