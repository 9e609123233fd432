// The distance constraint after the fill passes (IntervalFillOptions::distance_constraint_max_spread_m):
// each kinematic fill pulled, as little as its own uncertainty allows, towards the distances its marker
// keeps to its steadiest neighbours in view. Tits, Tilmanne & Dutoit 2018 keep a recovered marker within
// the distance distribution to its neighbours (their "space constraint"); here it is a weighted least
// squares around the kinematic fill, so that what the neighbours leave open (one or two of them fix a
// sphere or a circle, not a point) stays the reference's.
#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Dense>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "repair/fill_steps.h"

namespace kinrepair {
namespace {

struct Neighbour {
  int column = -1;
  double distance = 0;  // its median distance to the marker where both were seen
  double weight = 0;    // 1 / ((spread_factor x robust spread)^2 + floor^2)
};

double median_of(std::vector<double>& v) {
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// The distance statistics read at most this many frames, evenly thinned: a median and a MAD need no more.
constexpr int kStatisticsFrames = 2000;
// Fewer frames seen together than this say nothing about a distance's spread.
constexpr int kMinFramesTogether = 30;

// Marker column c's steadiest neighbours among `columns`, steadiest first.
std::vector<Neighbour> steady_neighbours(const MarkerTake& unmarked, int c, const std::vector<int>& columns,
                                         const IntervalFillOptions& o) {
  const int n = unmarked.num_frames();
  const int step = std::max(1, (n + kStatisticsFrames - 1) / kStatisticsFrames);
  std::vector<std::pair<double, Neighbour>> found;  // (spread, neighbour)
  std::vector<double> d;
  for (int q : columns) {
    if (q == c) continue;
    d.clear();
    for (int f = 0; f < n; f += step)
      if (unmarked.valid(f, c) && unmarked.valid(f, q)) d.push_back((unmarked.position(f, c) - unmarked.position(f, q)).norm());
    if (static_cast<int>(d.size()) < kMinFramesTogether) continue;
    const double median = median_of(d);
    for (double& x : d) x = std::abs(x - median);
    const double spread = 1.4826 * median_of(d);
    if (spread > o.distance_constraint_max_spread_m) continue;
    const double s = o.distance_constraint_spread_factor * spread;
    found.push_back({spread, {q, median, 1.0 / (s * s + o.distance_constraint_floor_m * o.distance_constraint_floor_m)}});
  }
  std::stable_sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Neighbour> out;
  for (std::size_t i = 0; i < found.size() && static_cast<int>(i) < o.distance_constraint_neighbours; ++i)
    out.push_back(found[i].second);
  return out;
}

// One interval of marker c: every filled sample not seen in `unmarked` and not placed by the own-body
// alignment, moved by a few Gauss-Newton steps of the weighted least squares.
void constrain_interval(const MarkerTake& unmarked, int c, const std::vector<int>& companions,
                        const std::vector<Neighbour>& neighbours, const RepairInterval& iv,
                        const IntervalFillOptions& o, MarkerTake& out) {
  const int n = unmarked.num_frames();
  const double rate = unmarked.rate > 0 ? unmarked.rate : 120.0;
  // Each distance's target: its value at the two borders blended across the interval where both
  // borders have it (a distance that is steady over the take still drifts a little with the pose), its
  // median elsewhere.
  const int b0 = iv.first - 1, b1 = iv.last + 1;
  auto border_distance = [&](int f, int q) {
    return f >= 0 && f < n && unmarked.valid(f, c) && unmarked.valid(f, q)
               ? (unmarked.position(f, c) - unmarked.position(f, q)).norm()
               : -1.0;
  };
  std::vector<double> at0, at1;
  for (const Neighbour& nb : neighbours) {
    at0.push_back(border_distance(b0, nb.column));
    at1.push_back(border_distance(b1, nb.column));
  }
  constexpr int kSteps = 5;
  constexpr double kStepTolerance_m = 1e-5;
  for (int f = iv.first; f <= iv.last; ++f) {
    if (unmarked.valid(f, c) || !out.valid(f, c)) continue;  // seen (written back), or left unfilled
    if (o.body_fit_min_markers > 0) {
      int seen = 0;
      for (int q : companions) seen += unmarked.valid(f, q);
      if (seen >= o.body_fit_min_markers) continue;
    }
    const double from_border = std::min(f - iv.first + 1, iv.last + 1 - f) / rate;
    const double sigma = o.distance_constraint_fill_sigma_m + o.distance_constraint_fill_sigma_per_s * from_border;
    const double w0 = 1.0 / (sigma * sigma);
    const double s = static_cast<double>(f - b0) / (b1 - b0);
    const Eigen::Vector3d p0 = out.position(f, c);
    Eigen::Vector3d p = p0;
    for (int step = 0; step < kSteps; ++step) {
      Eigen::Matrix3d a = w0 * Eigen::Matrix3d::Identity();
      Eigen::Vector3d b = w0 * (p0 - p);
      bool any = false;
      for (std::size_t t = 0; t < neighbours.size(); ++t) {
        const Neighbour& nb = neighbours[t];
        if (!unmarked.valid(f, nb.column)) continue;
        const Eigen::Vector3d r = p - unmarked.position(f, nb.column);
        const double length = r.norm();
        if (length < 1e-9) continue;
        const double target = at0[t] >= 0 && at1[t] >= 0 ? (1 - s) * at0[t] + s * at1[t] : nb.distance;
        const Eigen::Vector3d u = r / length;
        a += nb.weight * u * u.transpose();
        b -= nb.weight * (length - target) * u;
        any = true;
      }
      if (!any) break;
      const Eigen::Vector3d delta = a.ldlt().solve(b);
      p += delta;
      if (delta.norm() < kStepTolerance_m) break;
    }
    out.set(f, c, p);
  }
}

}  // namespace

void constrain_fills_to_neighbour_distances(const MarkerTake& unmarked, const std::vector<int>& columns,
                                            const std::vector<int>& joint_of_column,
                                            const std::vector<RepairInterval>& intervals,
                                            const IntervalFillOptions& o, int num_threads, MarkerTake& out) {
  if (o.distance_constraint_max_spread_m <= 0 || o.blend == BlendKind::kNone) return;
  // The intervals come sorted by marker: one task per marker (each writes only its own column of `out`).
  std::vector<std::pair<std::size_t, std::size_t>> runs;
  for (std::size_t i = 0; i < intervals.size();) {
    std::size_t end = i;
    while (end < intervals.size() && intervals[end].marker == intervals[i].marker) ++end;
    runs.push_back({i, end});
    i = end;
  }
  const std::string kinematic = blend_name(o.blend);
  tbb::task_arena arena(num_threads > 0 ? num_threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(0, static_cast<int>(runs.size()), [&](int r) {
      const auto [begin, end] = runs[static_cast<std::size_t>(r)];
      const int c = intervals[begin].marker;
      bool any = false;
      for (std::size_t e = begin; e < end; ++e) any = any || intervals[e].fill == kinematic;
      if (!any) return;
      const std::vector<Neighbour> neighbours = steady_neighbours(unmarked, c, columns, o);
      if (neighbours.empty()) return;
      std::vector<int> companions;  // the other markers on its main joint (the own-body alignment's)
      for (int q : columns)
        if (q != c && joint_of_column[q] == joint_of_column[c]) companions.push_back(q);
      for (std::size_t e = begin; e < end; ++e)
        if (intervals[e].fill == kinematic) constrain_interval(unmarked, c, companions, neighbours, intervals[e], o, out);
    });
  });
}

}  // namespace kinrepair
