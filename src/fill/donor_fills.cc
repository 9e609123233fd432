// Fills from other markers: pattern (one donor, Vicon's pattern fill) and rigid body (>= 3 donors,
// Kabsch fit from each border frame, core/rigid_fit.h).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "fill/fill_internal.h"
#include "kinrepair/core/rigid_fit.h"

namespace kinrepair::fill_internal {

double distance_spread(const MarkerTake& take, int a, int b, const GapJob& job, int window) {
  double sum = 0, sum2 = 0;
  int count = 0;
  auto add = [&](int f) {
    if (!take.valid(f, a) || !take.valid(f, b)) return;
    const double d = (take.position(f, a) - take.position(f, b)).norm();
    sum += d;
    sum2 += d * d;
    ++count;
  };
  for (int f = std::max(0, job.first - window); f < job.first; ++f) add(f);
  for (int f = job.last + 1; f <= std::min(take.num_frames() - 1, job.last + window); ++f) add(f);
  if (count < 2) return std::numeric_limits<double>::infinity();
  const double mean = sum / count;
  return std::sqrt(std::max(0.0, sum2 / count - mean * mean));
}

namespace {

// The frames a donor must be valid at: the gap and the border frames that exist.
int span_first(const GapJob& job) { return job.has_before ? job.first - 1 : job.first; }
int span_last(const GapJob& job) { return job.has_after ? job.last + 1 : job.last; }

bool valid_over(const MarkerTake& take, int marker, const GapJob& job) {
  for (int f = span_first(job); f <= span_last(job); ++f)
    if (!take.valid(f, marker)) return false;
  return true;
}

// Donor candidates valid over the gap, sorted by distance spread (best first, ties by index).
struct Candidate {
  int marker;
  double spread;
};
std::vector<Candidate> candidates(const MarkerTake& take, const GapJob& job, const FillOptions& options) {
  std::vector<int> pool = options.donors;
  if (pool.empty())
    for (int m = 0; m < take.num_markers(); ++m) pool.push_back(m);
  std::sort(pool.begin(), pool.end());
  pool.erase(std::unique(pool.begin(), pool.end()), pool.end());
  std::vector<Candidate> out;
  for (int d : pool) {
    if (d == job.marker || !valid_over(take, d, job)) continue;
    out.push_back({d, distance_spread(take, job.marker, d, job, options.donor_window_frames)});
  }
  std::stable_sort(out.begin(), out.end(), [](const Candidate& a, const Candidate& b) { return a.spread < b.spread; });
  return out;
}

std::string none_valid(const FillOptions& options) {
  return options.donors.empty() ? "no donor valid over the gap" : "none of the given donors is valid over the gap";
}

// Fraction of the way from the border before the gap to the border after it.
double blend(const GapJob& job, int f) { return static_cast<double>(f - job.first + 1) / (job.length() + 1); }

Eigen::Matrix3Xd donor_positions(const MarkerTake& take, const std::vector<int>& donors, int f) {
  Eigen::Matrix3Xd p(3, donors.size());
  for (std::size_t k = 0; k < donors.size(); ++k) p.col(k) = take.position(f, donors[k]);
  return p;
}

std::vector<Eigen::Vector3d> donor_points(const MarkerTake& take, const std::vector<int>& donors, int f) {
  std::vector<Eigen::Vector3d> p(donors.size());
  for (std::size_t k = 0; k < donors.size(); ++k) p[k] = take.position(f, donors[k]);
  return p;
}

// Second singular value of the donors' positions about their centroid: ~0 when they are collinear.
double spread(const Eigen::Matrix3Xd& p) {
  const Eigen::Matrix3Xd c = p.colwise() - p.rowwise().mean();
  return Eigen::JacobiSVD<Eigen::Matrix3Xd>(c).singularValues()(1);
}

}  // namespace

GapResult fill_pattern(const MarkerTake& take, const GapJob& job, const FillOptions& options) {
  GapResult r;
  const std::vector<Candidate> c = candidates(take, job, options);
  if (c.empty()) {
    r.why_not = none_valid(options);
    return r;
  }
  const int d = c.front().marker, m = job.marker;
  // Offsets target - donor at the borders; an edge gap keeps the one it has.
  const Eigen::Vector3d before = job.has_before ? Eigen::Vector3d(take.position(job.first - 1, m) - take.position(job.first - 1, d))
                                                : Eigen::Vector3d(take.position(job.last + 1, m) - take.position(job.last + 1, d));
  const Eigen::Vector3d after = job.has_after ? Eigen::Vector3d(take.position(job.last + 1, m) - take.position(job.last + 1, d))
                                              : before;
  r.positions.reserve(job.length());
  for (int f = job.first; f <= job.last; ++f) {
    const double u = blend(job, f);
    r.positions.push_back(take.position(f, d) + (1 - u) * before + u * after);
  }
  r.filled = true;
  return r;
}

GapResult fill_rigid(const MarkerTake& take, const GapJob& job, const FillOptions& options) {
  GapResult r;
  const std::vector<Candidate> c = candidates(take, job, options);
  if (c.empty()) {
    r.why_not = none_valid(options);
    return r;
  }
  const int ref = job.has_before ? job.first - 1 : job.last + 1;
  std::vector<int> donors;
  if (!options.donors.empty()) {
    for (const Candidate& k : c) donors.push_back(k.marker);
  } else {
    // Best-scoring first; a candidate that would leave the set collinear is skipped.
    for (const Candidate& k : c) {
      if (static_cast<int>(donors.size()) == options.rigid_auto_donors) break;
      donors.push_back(k.marker);
      if (donors.size() >= 3 && spread(donor_positions(take, donors, ref)) < options.rigid_min_spread)
        donors.pop_back();
    }
  }
  if (donors.size() < 3) {
    r.why_not = "fewer than 3 donors valid over the gap (" + std::to_string(donors.size()) + ")";
    return r;
  }
  std::vector<int> borders;
  if (job.has_before) borders.push_back(job.first - 1);
  if (job.has_after) borders.push_back(job.last + 1);
  std::vector<std::vector<Eigen::Vector3d>> border_donors;
  for (int b : borders) {
    border_donors.push_back(donor_points(take, donors, b));
    if (spread(donor_positions(take, donors, b)) < options.rigid_min_spread) {
      r.why_not = "donors collinear at frame " + std::to_string(b);
      return r;
    }
  }
  r.positions.reserve(job.length());
  for (int f = job.first; f <= job.last; ++f) {
    const std::vector<Eigen::Vector3d> now = donor_points(take, donors, f);
    Eigen::Vector3d est[2];
    for (std::size_t k = 0; k < borders.size(); ++k) {
      // Rigid motion (Kabsch, no scaling) of the donors from the border frame to frame f, applied to
      // the target's border position.
      const RigidFit tr = fit_rigid(static_cast<int>(now.size()), border_donors[k].data(), now.data());
      est[k] = tr.apply(take.position(borders[k], job.marker));
    }
    if (borders.size() == 1) {
      r.positions.push_back(est[0]);
    } else {
      const double u = blend(job, f);
      r.positions.push_back((1 - u) * est[0] + u * est[1]);
    }
  }
  r.filled = true;
  return r;
}

}  // namespace kinrepair::fill_internal
