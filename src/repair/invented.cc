#include "kinrepair/repair/invented.h"

#include <algorithm>
#include <climits>
#include <cmath>

namespace kinrepair {

InventedSummary find_invented(const MarkerTake& input, const std::vector<std::uint8_t>& changed,
                              const InventedOptions& options) {
  InventedSummary out;
  const int n = input.num_frames(), m = input.num_markers();
  if (n == 0 || m == 0 || changed.size() != static_cast<std::size_t>(n) * static_cast<std::size_t>(m)) return out;
  const double rate = input.rate > 0 ? input.rate : 1.0;
  const int window = std::max(1, static_cast<int>(std::lround(options.window_s * rate)));
  // Frames with too few markers in view: their pose is the reference's bridge, not a solve.
  std::vector<std::uint8_t> bare(static_cast<std::size_t>(n), 0);
  for (int f = 0; f < n; ++f) {
    int seen = 0;
    for (int c = 0; c < m; ++c) seen += input.valid(f, c) ? 1 : 0;
    bare[static_cast<std::size_t>(f)] = seen < options.min_frame_markers;
  }
  std::vector<int> last_seen(static_cast<std::size_t>(n)), next_seen(static_cast<std::size_t>(n));
  for (int c = 0; c < m; ++c) {
    // Distance to the marker's nearest observation, from both sides.
    int last = INT_MIN / 2;
    for (int f = 0; f < n; ++f) {
      if (input.valid(f, c)) last = f;
      last_seen[static_cast<std::size_t>(f)] = last;
    }
    int next = INT_MAX / 2;
    for (int f = n - 1; f >= 0; --f) {
      if (input.valid(f, c)) next = f;
      next_seen[static_cast<std::size_t>(f)] = next;
    }
    int frames = 0;
    for (int f = 0; f < n; ++f) {
      if (!changed[static_cast<std::size_t>(f) * m + c]) continue;
      const int gap = std::min(f - last_seen[static_cast<std::size_t>(f)], next_seen[static_cast<std::size_t>(f)] - f);
      if (gap > window || bare[static_cast<std::size_t>(f)]) ++frames;
    }
    if (frames == 0) continue;
    InventedMarker im{c, frames, static_cast<double>(frames) / n};
    out.samples += static_cast<std::size_t>(frames);
    if (im.fraction > out.max_fraction) out.max_fraction = im.fraction, out.worst_column = c;
    out.markers.push_back(im);
  }
  return out;
}

}  // namespace kinrepair
