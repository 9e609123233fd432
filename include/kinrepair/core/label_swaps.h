// Label swaps found from the markers' own paths: the repair's path test (our addition to Algorithm 1),
// also used by the automatic subject to keep swaps out of its statistics.
//
// The model-based tests of the repair see a swap only where the swapped samples are far from the
// reference. Two markers on one small segment (the first and fifth metatarsal heads with the heel: an
// isosceles triangle) traded between frames keep every distance the segment could check, and the robust
// reference turns the segment to fit one of them, so only the other is found far; the distance-based
// relabelling then has no partner to give the sample back to. The paths themselves show it: at the
// frame where two labels trade places each label jumps to where the other one was heading, and at the
// frame where they trade back again. A tracker would have assigned the samples the other way round.
#pragma once

#include <vector>

#include "kinrepair/core/marker_take.h"

namespace kinrepair {

struct PathSwapOptions {
  // A frame pair (f - 1, f) is a trade of labels a and b when both move by more than min_jump_m in
  // total from where their paths were heading (constant velocity from f - 2 and f - 1, or the position
  // of f - 1 where f - 2 is missing) and the crossed assignment misses those predictions by at most
  // max_cross_ratio of that. Markers never come within min_jump_m of each other's paths between two
  // frames otherwise; noise at 120-240 Hz is a millimetre.
  double min_jump_m = 0.02;
  double max_cross_ratio = 0.25;
  // Only pairs whose predicted positions are this close are tried (a swap needs two labels that a
  // labelling program could confuse).
  double max_pair_distance_m = 0.3;
  // A trade and the next trade of the same pair within this many seconds bound a swapped span; a trade
  // with no second one (the take ends, or a gap ends it) is not used: too little evidence.
  double max_span_s = 2.0;
};

// A span of frames [first, last] in which the samples of columns a and b carry each other's marker.
struct PathSwap {
  int a = -1, b = -1;  // take columns, a < b
  int first = 0, last = -1;
};

// The swapped spans of the take's columns `columns` (others are not tried), sorted by first frame, then
// columns; spans of one column never overlap (a later span that would is dropped). rate in Hz (0: 120).
std::vector<PathSwap> find_path_swaps(const MarkerTake& take, const std::vector<int>& columns, double rate,
                                      const PathSwapOptions& options = {});

}  // namespace kinrepair
