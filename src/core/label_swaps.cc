#include "kinrepair/core/label_swaps.h"

#include <algorithm>
#include <map>
#include <utility>

namespace kinrepair {

std::vector<PathSwap> find_path_swaps(const MarkerTake& take, const std::vector<int>& columns, double rate,
                                      const PathSwapOptions& options) {
  const int n = take.num_frames();
  const int max_span = std::max(1, static_cast<int>(options.max_span_s * (rate > 0 ? rate : 120.0)));
  // Where a column's path was heading at frame f (constant velocity where two frames are seen).
  auto predicted = [&](int f, int c) -> Eigen::Vector3d {
    const Eigen::Vector3d& p = take.position(f - 1, c);
    return f >= 2 && take.valid(f - 2, c) ? Eigen::Vector3d(2.0 * p - take.position(f - 2, c)) : p;
  };
  // The trades of each pair of columns, in frame order.
  std::map<std::pair<int, int>, std::vector<int>> trades;
  std::vector<int> seen;
  std::vector<Eigen::Vector3d> heading;
  for (int f = 1; f < n; ++f) {
    seen.clear();
    heading.clear();
    for (int c : columns)
      if (c >= 0 && take.valid(f - 1, c) && take.valid(f, c)) {
        seen.push_back(c);
        heading.push_back(predicted(f, c));
      }
    for (std::size_t i = 0; i < seen.size(); ++i)
      for (std::size_t j = i + 1; j < seen.size(); ++j) {
        if ((heading[i] - heading[j]).norm() > options.max_pair_distance_m) continue;
        const Eigen::Vector3d& xi = take.position(f, seen[i]);
        const Eigen::Vector3d& xj = take.position(f, seen[j]);
        const double stay = (xi - heading[i]).norm() + (xj - heading[j]).norm();
        if (stay <= options.min_jump_m) continue;
        const double cross = (xi - heading[j]).norm() + (xj - heading[i]).norm();
        if (cross <= options.max_cross_ratio * stay)
          trades[std::minmax(seen[i], seen[j])].push_back(f);
      }
  }
  std::vector<PathSwap> spans;
  for (const auto& [pair, frames] : trades) {
    for (std::size_t t = 0; t + 1 < frames.size();) {
      if (frames[t + 1] - frames[t] <= max_span) {
        spans.push_back({pair.first, pair.second, frames[t], frames[t + 1] - 1});
        t += 2;
      } else {
        ++t;  // a trade with no partner close enough: not used
      }
    }
  }
  std::sort(spans.begin(), spans.end(), [](const PathSwap& p, const PathSwap& q) {
    return p.first != q.first ? p.first < q.first : (p.a != q.a ? p.a < q.a : p.b < q.b);
  });
  // A column in two overlapping spans: the earlier one stands.
  std::map<int, int> busy_until;
  std::vector<PathSwap> kept;
  for (const PathSwap& s : spans) {
    auto until = [&](int c) {
      const auto it = busy_until.find(c);
      return it == busy_until.end() ? -1 : it->second;
    };
    if (until(s.a) >= s.first || until(s.b) >= s.first) continue;
    busy_until[s.a] = busy_until[s.b] = s.last;
    kept.push_back(s);
  }
  return kept;
}

}  // namespace kinrepair
