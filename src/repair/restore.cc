// The last word on what changed: samples the options say must stay as they were are put back bit for
// bit, and the changed-sample mask of the result is made from the intervals that remain.
#include <algorithm>

#include "repair/repair_state.h"

namespace kinrepair {

void restore_kept_samples(const RepairState& s, RepairResult& result) {
  const MarkerTake& take = s.input;
  const int n = s.frames;
  if (s.options.gaps_only)  // what was seen stays bit for bit (the fills only wrote missing samples)
    for (int f = 0; f < n; ++f)
      for (int c = 0; c < take.num_markers(); ++c)
        if (take.valid(f, c)) result.repaired.set(f, c, take.position(f, c));
  // Markers kept out of the repair: as they were, bit for bit (a relabelled swap may have moved a
  // sample into one; the relabelled intervals of such markers go too).
  for (int c = 0; c < take.num_markers(); ++c) {
    if (s.may_change[static_cast<std::size_t>(c)]) continue;
    ++result.kept_markers;
    for (int f = 0; f < n; ++f) {
      result.repaired.position(f, c) = take.position(f, c);
      result.repaired.set_valid(f, c, take.valid(f, c));
    }
  }
  if (result.kept_markers > 0)
    std::erase_if(result.intervals, [&](const RepairInterval& iv) { return !s.may_change[static_cast<std::size_t>(iv.marker)]; });
  result.changed.assign(static_cast<std::size_t>(n) * take.num_markers(), 0);
  for (const auto& iv : result.intervals)
    for (int f = iv.first; f <= iv.last; ++f) result.changed[static_cast<std::size_t>(f) * take.num_markers() + iv.marker] = 1;
}

}  // namespace kinrepair
