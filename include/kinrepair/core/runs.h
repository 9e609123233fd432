// Runs of frames: the maximal stretches of consecutive frames on which something holds.
//
// Gaps (the runs of a marker's invalid frames), detected intervals, masks shown in the report and the
// corruption's events are all runs of frames. find_runs and find_equal_runs are the one loop that finds
// them: frames are 0-based, a run is [first, last] inclusive, runs come in frame order, do not overlap
// and are maximal (the frame before and the frame after a run do not belong to it).
#pragma once

#include <type_traits>
#include <utility>
#include <vector>

namespace kinrepair {

struct FrameRun {
  int first = 0;  // 0-based, inclusive
  int last = 0;
  int length() const { return last - first + 1; }
  friend bool operator==(const FrameRun&, const FrameRun&) = default;
};

// The runs of frames f in [0, frames) on which pred(f) is true. pred is called once per frame, in order.
// Example: pred true on frames 1, 2, 4 of 6 frames gives {1, 2}, {4, 4}.
template <class Pred>
std::vector<FrameRun> find_runs(int frames, Pred&& pred) {
  std::vector<FrameRun> runs;
  bool in_run = false;
  for (int f = 0; f < frames; ++f) {
    if (!pred(f)) {
      in_run = false;
    } else if (in_run) {
      runs.back().last = f;
    } else {
      runs.push_back({f, f});
      in_run = true;
    }
  }
  return runs;
}

// The runs of frames f in [0, frames) on which key(f) has one value, each with that value, every frame
// in one run (so the runs cover all the frames). key is called once per frame, in order; its values are
// compared with ==. Example: keys -1, 3, 3, 5, -1 give ({0, 0}, -1), ({1, 2}, 3), ({3, 3}, 5), ({4, 4}, -1).
template <class Key>
auto find_equal_runs(int frames, Key&& key) {
  using Value = std::decay_t<decltype(key(0))>;
  std::vector<std::pair<FrameRun, Value>> runs;
  for (int f = 0; f < frames; ++f) {
    Value v = key(f);
    if (!runs.empty() && runs.back().second == v) {
      runs.back().first.last = f;
    } else {
      runs.push_back({FrameRun{f, f}, std::move(v)});
    }
  }
  return runs;
}

}  // namespace kinrepair
