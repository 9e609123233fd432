// The local fill (FillOptions::local_*): the marker as a linear function of its neighbourhood's shape,
// in a frame the neighbourhood carries, learned from the rest of the take.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "fill/fill_internal.h"

namespace kinrepair::fill_internal {
namespace {

// At most this many training frames, evenly thinned: the regression has a few dozen unknowns.
constexpr int kMaxTrainingFrames = 2000;
// Anchors closer to collinear than this (the third's distance from the line of the first two, metres)
// give no frame.
constexpr double kMinFrameWidth_m = 0.005;

// An orthonormal frame of three points: origin a, x towards b, z normal to the plane of a, b, c.
struct LocalFrame {
  Eigen::Vector3d origin;
  Eigen::Matrix3d axes;  // columns x, y, z in lab coordinates
  bool ok = false;
  Eigen::Vector3d to_local(const Eigen::Vector3d& p) const { return axes.transpose() * (p - origin); }
  Eigen::Vector3d to_lab(const Eigen::Vector3d& l) const { return origin + axes * l; }
};

LocalFrame local_frame(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  LocalFrame fr;
  fr.origin = a;
  const Eigen::Vector3d ab = b - a;
  if (ab.norm() < kMinFrameWidth_m) return fr;
  const Eigen::Vector3d x = ab.normalized();
  const Eigen::Vector3d n = x.cross(c - a);
  if (n.norm() < kMinFrameWidth_m) return fr;
  const Eigen::Vector3d z = n.normalized();
  fr.axes.col(0) = x;
  fr.axes.col(1) = z.cross(x);
  fr.axes.col(2) = z;
  fr.ok = true;
  return fr;
}

}  // namespace

GapResult fill_local(const MarkerTake& take, const GapJob& job, const FillOptions& options) {
  GapResult r;
  const int n = take.num_frames(), target = job.marker;
  // Neighbours valid over the gap and its borders, by local_donor_rank, then steadiest (distance to the
  // target) first.
  std::vector<std::pair<double, int>> pool;
  std::vector<int> rank_of(static_cast<std::size_t>(take.num_markers()), 0);
  if (!options.local_donor_rank.empty())
    for (std::size_t i = 0; i < options.donors.size() && i < options.local_donor_rank.size(); ++i)
      rank_of[static_cast<std::size_t>(options.donors[i])] = options.local_donor_rank[i];
  {
    std::vector<int> ids = options.donors;
    if (ids.empty())
      for (int m = 0; m < take.num_markers(); ++m) ids.push_back(m);
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    const int lo = job.has_before ? job.first - 1 : job.first, hi = job.has_after ? job.last + 1 : job.last;
    for (int d : ids) {
      if (d == target) continue;
      bool over = true;
      for (int f = lo; f <= hi && over; ++f) over = take.valid(f, d);
      if (!over) continue;
      const double s = distance_spread(take, target, d, job, options.donor_window_frames);
      if (std::isfinite(s)) pool.push_back({s, d});
    }
    std::stable_sort(pool.begin(), pool.end(), [&rank_of](const auto& a, const auto& b) {
      const int ra = rank_of[static_cast<std::size_t>(a.second)], rb = rank_of[static_cast<std::size_t>(b.second)];
      return ra != rb ? ra < rb : a.first < b.first;
    });
  }
  const int ref = job.has_before ? job.first - 1 : job.last + 1;
  // Three anchors that span a frame at the border, then the feature markers.
  std::vector<int> anchors, features;
  for (const auto& [s, d] : pool) {
    if (anchors.size() < 3) {
      anchors.push_back(d);
      if (anchors.size() == 3 &&
          !local_frame(take.position(ref, anchors[0]), take.position(ref, anchors[1]), take.position(ref, anchors[2])).ok)
        anchors.pop_back();
    } else if (static_cast<int>(features.size()) < options.local_feature_markers) {
      features.push_back(d);
    }
  }
  if (anchors.size() < 3) {
    r.why_not = "fewer than 3 neighbours valid over the gap that span a frame (" + std::to_string(anchors.size()) + ")";
    return r;
  }
  const int dims = 3 + 3 * static_cast<int>(features.size());
  // The features of frame f in its frame: the anchors' shape (b's x, c's x and y), the feature markers'
  // local positions. Frames whose anchors give no frame have none.
  auto describe = [&](int f, LocalFrame& fr, Eigen::VectorXd& phi) {
    fr = local_frame(take.position(f, anchors[0]), take.position(f, anchors[1]), take.position(f, anchors[2]));
    if (!fr.ok) return false;
    phi.resize(dims);
    const Eigen::Vector3d b = fr.to_local(take.position(f, anchors[1])), c = fr.to_local(take.position(f, anchors[2]));
    phi(0) = b.x(), phi(1) = c.x(), phi(2) = c.y();
    for (std::size_t k = 0; k < features.size(); ++k) phi.segment<3>(3 + 3 * static_cast<int>(k)) = fr.to_local(take.position(f, features[k]));
    return true;
  };
  // Training frames: the marker and all its neighbours seen, outside the gap.
  const int wlo = options.local_window_frames > 0 ? std::max(0, job.first - options.local_window_frames) : 0;
  const int whi = options.local_window_frames > 0 ? std::min(n - 1, job.last + options.local_window_frames) : n - 1;
  std::vector<int> frames;
  for (int f = wlo; f <= whi; ++f) {
    if (f >= job.first && f <= job.last) continue;
    bool all = take.valid(f, target);
    for (int d : anchors) all = all && take.valid(f, d);
    for (int d : features) all = all && take.valid(f, d);
    if (all) frames.push_back(f);
  }
  const int step = std::max<int>(1, (static_cast<int>(frames.size()) + kMaxTrainingFrames - 1) / kMaxTrainingFrames);
  Eigen::MatrixXd x(dims, 0);
  Eigen::MatrixXd y(3, 0);
  {
    std::vector<Eigen::VectorXd> xs;
    std::vector<Eigen::Vector3d> ys;
    LocalFrame fr;
    Eigen::VectorXd phi;
    for (std::size_t i = 0; i < frames.size(); i += static_cast<std::size_t>(step))
      if (describe(frames[i], fr, phi)) {
        xs.push_back(phi);
        ys.push_back(fr.to_local(take.position(frames[i], target)));
      }
    x.resize(dims, static_cast<Eigen::Index>(xs.size()));
    y.resize(3, static_cast<Eigen::Index>(ys.size()));
    for (std::size_t i = 0; i < xs.size(); ++i) x.col(static_cast<Eigen::Index>(i)) = xs[i], y.col(static_cast<Eigen::Index>(i)) = ys[i];
  }
  const int count = static_cast<int>(x.cols());
  if (count < std::max(30, 3 * (dims + 1))) {
    r.why_not = "too few frames with the marker and its neighbours seen (" + std::to_string(count) + ")";
    return r;
  }
  // Ridge regression on standardised features, the intercept free: local(f) = mean_y + W (phi - mean) / sd.
  const Eigen::VectorXd mean_x = x.rowwise().mean();
  const Eigen::Vector3d mean_y = y.rowwise().mean();
  Eigen::MatrixXd xc = x.colwise() - mean_x;
  Eigen::VectorXd sd = (xc.array().square().rowwise().sum() / count).sqrt();
  for (int i = 0; i < dims; ++i) sd(i) = std::max(sd(i), 1e-6);
  xc = sd.cwiseInverse().asDiagonal() * xc;
  const Eigen::MatrixXd yc = y.colwise() - mean_y;
  Eigen::MatrixXd a = xc * xc.transpose();
  a.diagonal().array() += options.local_ridge * count;
  const Eigen::MatrixXd w = a.ldlt().solve(xc * yc.transpose()).transpose();  // 3 x dims
  auto predict = [&](int f, LocalFrame& fr, Eigen::Vector3d& local) {
    Eigen::VectorXd phi;
    if (!describe(f, fr, phi)) return false;
    local = mean_y + w * sd.cwiseInverse().cwiseProduct(phi - mean_x);
    return true;
  };
  // The offsets to the marker at the borders, in the local frame, blended across the gap.
  Eigen::Vector3d off[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  bool have[2] = {false, false};
  for (int side = 0; side < 2; ++side) {
    const bool exists = side == 0 ? job.has_before : job.has_after;
    if (!exists) continue;
    const int f = side == 0 ? job.first - 1 : job.last + 1;
    LocalFrame fr;
    Eigen::Vector3d local;
    if (!predict(f, fr, local)) {
      r.why_not = "the neighbours give no frame at frame " + std::to_string(f);
      return r;
    }
    off[side] = fr.to_local(take.position(f, target)) - local;
    have[side] = true;
  }
  if (!have[0]) off[0] = off[1];
  if (!have[1]) off[1] = off[0];
  r.positions.reserve(static_cast<std::size_t>(job.length()));
  for (int f = job.first; f <= job.last; ++f) {
    LocalFrame fr;
    Eigen::Vector3d local;
    if (!predict(f, fr, local)) {
      r.positions.clear();
      r.why_not = "the neighbours give no frame at frame " + std::to_string(f);
      return r;
    }
    const double u = static_cast<double>(f - job.first + 1) / (job.length() + 1);
    r.positions.push_back(fr.to_lab(local + (1 - u) * off[0] + u * off[1]));
  }
  r.filled = true;
  return r;
}

}  // namespace kinrepair::fill_internal
