// The repair pipeline (see repair/repair.h and docs/repair.md).
#include "kinrepair/repair/repair.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <limits>
#include <numbers>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <fmt/format.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "kinrepair/core/error.h"
#include "kinrepair/fill/fill.h"
#include "kinrepair/repair/invented.h"
#include "kinrepair/subject/skinning.h"

namespace kinrepair {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double rotation_angle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(((a * b.transpose()).trace() - 1.0) * 0.5, -1.0, 1.0);
  return std::acos(c);
}

// Hermite blend of border offsets over t in [0, T] (frames). p0/v0 at 0, p1/v1 at T; v per frame.
Eigen::Vector3d hermite(BlendKind kind, double t, double span, const Eigen::Vector3d& p0, const Eigen::Vector3d& v0,
                        const Eigen::Vector3d& p1, const Eigen::Vector3d& v1) {
  const double u = t / span;
  const double u2 = u * u, u3 = u2 * u;
  if (kind == BlendKind::kQuintic) {
    const double u4 = u3 * u, u5 = u4 * u;
    const double h0 = 1 - 10 * u3 + 15 * u4 - 6 * u5;
    const double h1 = u - 6 * u3 + 8 * u4 - 3 * u5;
    const double h4 = -4 * u3 + 7 * u4 - 3 * u5;
    const double h5 = 10 * u3 - 15 * u4 + 6 * u5;
    return h0 * p0 + h1 * span * v0 + h4 * span * v1 + h5 * p1;
  }
  const double h00 = 2 * u3 - 3 * u2 + 1;
  const double h10 = u3 - 2 * u2 + u;
  const double h01 = -2 * u3 + 3 * u2;
  const double h11 = u3 - u2;
  return h00 * p0 + h10 * span * v0 + h01 * p1 + h11 * span * v1;
}

// Donor check (IntervalFillOptions::donor_check_m, repair.h): the (at most three) neighbours whose
// distance to the marker stays most nearly constant around an interval, steadiest first.
std::vector<int> near_rigid_donors(const MarkerTake& unmarked, int column, int first, int last,
                                              const std::vector<int>& candidates, const IntervalFillOptions& o) {
  const int n = unmarked.num_frames();
  std::vector<std::pair<double, int>> found;  // (spread, column)
  for (int c : candidates) {
    if (c == column) continue;
    bool throughout = true;
    for (int f = first - 1; f <= last + 1 && throughout; ++f) throughout = unmarked.valid(f, c);
    if (!throughout) continue;
    double sum = 0, sum2 = 0;
    int count = 0;
    auto add = [&](int f) {
      if (!unmarked.valid(f, c) || !unmarked.valid(f, column)) return;
      const double d = (unmarked.position(f, c) - unmarked.position(f, column)).norm();
      sum += d, sum2 += d * d, ++count;
    };
    for (int f = std::max(0, first - o.donor_window_frames); f < first; ++f) add(f);
    for (int f = last + 1; f <= std::min(n - 1, last + o.donor_window_frames); ++f) add(f);
    if (count < 10) continue;  // too little seen together to call it rigid
    const double mean = sum / count;
    const double spread = std::sqrt(std::max(0.0, sum2 / count - mean * mean));
    if (spread >= o.donor_rigidity_m) continue;
    found.push_back({spread, c});
  }
  std::sort(found.begin(), found.end());  // spread, then column on ties
  std::vector<int> out;
  for (std::size_t i = 0; i < found.size() && i < 3; ++i) out.push_back(found[i].second);
  return out;
}

// The largest change of a distance between two of the donors over frames [first, last] (all valid there).
double donor_spread(const MarkerTake& take, const std::vector<int>& donors, int first, int last) {
  double spread = 0;
  for (std::size_t p = 0; p < donors.size(); ++p)
    for (std::size_t q = p + 1; q < donors.size(); ++q) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (int f = first; f <= last; ++f) {
        const double d = (take.position(f, donors[p]) - take.position(f, donors[q])).norm();
        lo = std::min(lo, d), hi = std::max(hi, d);
      }
      spread = std::max(spread, hi - lo);
    }
  return spread;
}

// The pose offsets' features of one pose: 1 (the intercept), then the nine entries of each of `joints`'
// local rotations (all of unit scale), into `row` (1 + 9 joints long).
template <typename Row>
void pose_features(const Skeleton& skeleton, const std::vector<int>& joints, const RigidTransform* pose, Row&& row) {
  row(0) = 1.0;
  for (std::size_t q = 0; q < joints.size(); ++q) {
    const int j = joints[q];
    const Eigen::Matrix3d local = pose[skeleton.joint(j).parent].rotation.transpose() * pose[j].rotation;
    for (int e = 0; e < 9; ++e) row(1 + 9 * static_cast<int>(q) + e) = local(e % 3, e / 3);
  }
}

// Own-body alignment (IntervalFillOptions::body_fit_min_markers) of one marker's X̂ column over frames
// [first, last]: `companions` are the other layout markers on its main joint; `rebuilt` and `bad` are
// frame-major per layout marker, `take_column` maps them to `take`'s columns. Frames where too few
// companions are seen and unmarked, or where their fit misses the bar, are left as they are.
void align_to_own_body(const MarkerTake& take, const std::vector<int>& take_column, const std::vector<int>& companions,
                       const std::vector<Eigen::Vector3d>& rebuilt, const std::vector<std::uint8_t>& bad, int first,
                       int last, const IntervalFillOptions& o, std::vector<Eigen::Vector3d>& rebuilt_column,
                       std::vector<Eigen::Matrix3d>& rotation_column) {
  const int m = static_cast<int>(take_column.size());
  const auto most = static_cast<Eigen::Index>(companions.size());
  if (o.body_fit_min_markers <= 0 || most < o.body_fit_min_markers) return;
  Eigen::Matrix3Xd from(3, most), to(3, most);
  for (int f = first; f <= last; ++f) {
    Eigen::Index count = 0;
    for (int q : companions) {
      const std::size_t at = static_cast<std::size_t>(f) * m + q;
      if (bad[at] || !take.valid(f, take_column[q])) continue;
      from.col(count) = rebuilt[at];
      to.col(count) = take.position(f, take_column[q]);
      ++count;
    }
    if (count < o.body_fit_min_markers) continue;
    const Eigen::Matrix4d fit = Eigen::umeyama(from.leftCols(count), to.leftCols(count), false);
    const Eigen::Matrix3d rotation = fit.topLeftCorner<3, 3>();
    const Eigen::Vector3d shift = fit.topRightCorner<3, 1>();
    const double worst =
        ((rotation * from.leftCols(count)).colwise() + shift - to.leftCols(count)).colwise().norm().maxCoeff();
    if (worst > o.body_fit_max_residual_m) continue;
    rebuilt_column[f] = rotation * rebuilt_column[f] + shift;
    if (!rotation_column.empty()) rotation_column[f] = rotation * rotation_column[f];
  }
}

}  // namespace

const char* interval_reason_name(IntervalReason r) {
  switch (r) {
    case IntervalReason::kMissing: return "missing";
    case IntervalReason::kFarFromReference: return "far-from-reference";
    case IntervalReason::kJointDisagreement: return "joint-disagreement";
    case IntervalReason::kRelabelled: return "relabelled";
  }
  return "?";
}

const char* blend_name(BlendKind b) {
  switch (b) {
    case BlendKind::kCubic: return "kinematic-cubic";
    case BlendKind::kQuintic: return "kinematic-quintic";
    case BlendKind::kNone: return "reference";
  }
  return "?";
}

std::vector<RepairInterval> make_intervals(const std::vector<std::uint8_t>& bad,
                                           const std::vector<std::uint8_t>& reason,
                                           const std::vector<std::uint8_t>& observed_valid, int num_frames,
                                           const std::vector<int>& take_column, const IntervalFillOptions& options) {
  const int m = static_cast<int>(take_column.size());
  const int n = num_frames;
  std::vector<RepairInterval> out;
  auto at = [m](int f, int k) { return static_cast<std::size_t>(f) * m + k; };
  for (int k = 0; k < m; ++k) {
    if (take_column[k] < 0) continue;
    std::vector<RepairInterval> runs;
    for (int f = 0; f < n;) {
      if (!bad[at(f, k)]) {
        ++f;
        continue;
      }
      int e = f;
      while (e + 1 < n && bad[at(e + 1, k)]) ++e;
      RepairInterval r;
      r.marker = take_column[k];
      r.first = std::max(0, f - options.padding_frames);
      r.last = std::min(n - 1, e + options.padding_frames);
      if (!runs.empty() && r.first - runs.back().last - 1 <= options.merge_gap_frames) {
        runs.back().last = r.last;
      } else {
        runs.push_back(r);
      }
      f = e + 1;
    }
    for (auto& r : runs) {
      std::uint8_t best = 255;
      int missing = 0;
      for (int f = r.first; f <= r.last; ++f) {
        if (bad[at(f, k)]) best = std::min(best, reason[at(f, k)]);
        if (!observed_valid[at(f, k)]) ++missing;
      }
      r.reason = static_cast<IntervalReason>(best == 255 ? 0 : best);
      r.frames_missing = missing;
      out.push_back(r);
    }
  }
  std::sort(out.begin(), out.end(), [](const RepairInterval& a, const RepairInterval& b) {
    return a.marker != b.marker ? a.marker < b.marker : a.first < b.first;
  });
  return out;
}

void fill_interval(const MarkerTake& input, const std::vector<Eigen::Vector3d>& rebuilt, int column,
                   const std::vector<std::uint8_t>& bad_column, RepairInterval& interval,
                   const IntervalFillOptions& options, double rate, MarkerTake& out,
                   const std::vector<Eigen::Matrix3d>* joint_rotation) {
  const int n = input.num_frames();
  // A frame that can serve as a border: observed and not marked.
  auto good = [&](int f) { return f >= 0 && f < n && input.valid(f, column) && !bad_column[f]; };
  // Offsets D = X̂ - X, in the marker's joint frame when its rotations are given: what the reference gets
  // wrong at the borders (the subject's marker placement, a joint's twist) is fixed to the bone, and a
  // blend in lab axes would keep it pointing the same way while the limb turns through the interval.
  auto offset = [&](int f) -> Eigen::Vector3d {
    const Eigen::Vector3d d = rebuilt[f] - input.position(f, column);
    return joint_rotation ? Eigen::Vector3d((*joint_rotation)[f].transpose() * d) : d;
  };
  auto to_lab = [&](int f, const Eigen::Vector3d& d) -> Eigen::Vector3d {
    return joint_rotation ? Eigen::Vector3d((*joint_rotation)[f] * d) : d;
  };

  // Border search: among the good frames up to search_window further out, the one where X and X̂ move
  // most alike (smallest velocity offset); the nearest on ties.
  auto velocity_mismatch = [&](int f, int dir) {
    const int g = f - dir;  // the neighbour further out
    if (!good(g)) return 1e9;
    return (offset(f) - offset(g)).norm();
  };
  int b0 = interval.first - 1, b1 = interval.last + 1;
  if (options.blend != BlendKind::kNone && options.search_window > 0) {
    if (good(b0)) {
      double best = velocity_mismatch(b0, 1);
      for (int f = b0 - 1; f >= interval.first - 1 - options.search_window && good(f); --f) {
        const double v = velocity_mismatch(f, 1);
        if (v < best) best = v, b0 = f;
      }
    }
    if (good(b1)) {
      double best = velocity_mismatch(b1, -1);
      for (int f = b1 + 1; f <= interval.last + 1 + options.search_window && good(f); ++f) {
        const double v = velocity_mismatch(f, -1);
        if (v < best) best = v, b1 = f;
      }
    }
  }
  const bool has_start = good(b0), has_end = good(b1);
  if (has_start) interval.first = b0 + 1;
  if (has_end) interval.last = b1 - 1;

  if (options.blend == BlendKind::kNone) {
    for (int f = interval.first; f <= interval.last; ++f) out.set(f, column, rebuilt[f]);
    return;
  }
  const double vmax = rate > 0 ? options.max_velocity_offset_m_per_s / rate : options.max_velocity_offset_m_per_s;
  auto clamp_velocity = [vmax](Eigen::Vector3d v) { return v.cwiseMax(-vmax).cwiseMin(vmax); };
  // Velocity offset at a border: central difference over two frames outward (Algorithm 2), one frame
  // when only that exists, 0 when none.
  auto border_velocity = [&](int f, int dir) -> Eigen::Vector3d {  // dir: -1 start border, +1 end border
    if (good(f + 2 * dir) && good(f + dir)) return clamp_velocity(0.5 * dir * (offset(f + 2 * dir) - offset(f)));
    if (good(f + dir)) return clamp_velocity(dir * (offset(f + dir) - offset(f)));
    return Eigen::Vector3d::Zero();
  };
  if (!has_start && !has_end) {
    for (int f = interval.first; f <= interval.last; ++f) out.set(f, column, rebuilt[f]);
    return;
  }
  if (!has_start || !has_end) {  // at a clip end: the one border's offset, held
    const Eigen::Vector3d p = offset(has_start ? b0 : b1);
    for (int f = interval.first; f <= interval.last; ++f) out.set(f, column, rebuilt[f] - to_lab(f, p));
    return;
  }
  const Eigen::Vector3d p0 = offset(b0), p1 = offset(b1);
  const Eigen::Vector3d v0 = border_velocity(b0, -1), v1 = border_velocity(b1, +1);
  const double span = b1 - b0;
  // Short intervals: the real trajectory's own Hermite interpolation between the borders is more exact
  // than a reference a few cm off the path; blend towards it, fully at 1 frame, not at all from
  // interpolate_frames frames on (chosen on the evaluation suite, docs/notes/repair-experiments.md).
  const int length = b1 - b0 - 1;
  const double w = options.interpolate_frames > 0
                       ? std::max(0.0, 1.0 - static_cast<double>(length - 1) / options.interpolate_frames)
                       : 0.0;
  Eigen::Vector3d x0 = input.position(b0, column), x1 = input.position(b1, column), xv0 = Eigen::Vector3d::Zero(),
                  xv1 = Eigen::Vector3d::Zero();
  if (w > 0.0) {
    if (good(b0 - 1)) xv0 = x0 - input.position(b0 - 1, column);
    if (good(b1 + 1)) xv1 = input.position(b1 + 1, column) - x1;
  }
  for (int f = interval.first; f <= interval.last; ++f) {
    Eigen::Vector3d p = rebuilt[f] - to_lab(f, hermite(options.blend, f - b0, span, p0, v0, p1, v1));
    if (w > 0.0) p = (1.0 - w) * p + w * hermite(BlendKind::kCubic, f - b0, span, x0, xv0, x1, xv1);
    out.set(f, column, p);
  }
}

Eigen::Vector3d PoseOffsetModel::local_offset(const Skeleton& skeleton, const RigidTransform* pose) const {
  Eigen::RowVectorXd phi(weights.rows());
  pose_features(skeleton, joints, pose, phi);
  Eigen::Vector3d deviation = (phi * weights).transpose() - mean;
  if (const double norm = deviation.norm(); norm > cap) deviation *= cap / norm;
  return mean + deviation;
}

PoseOffsetModel fit_pose_offset_model(const Skeleton& skeleton, const JointTrajectory& reference, int joint,
                                      const std::vector<Eigen::Matrix3d>& joint_rotation, const MarkerTake& input,
                                      int column, const std::vector<std::uint8_t>& bad_column,
                                      const std::vector<Eigen::Vector3d>& rebuilt, double ridge, int reach) {
  constexpr int kMinTrainingFrames = 60;
  // Training frames: every one where the marker was seen, thinned to at most kMaxTrainingFrames evenly
  // over the take (neighbouring frames add little new pose; the fit's cost stays bounded on long takes).
  constexpr int kMaxTrainingFrames = 2000;
  PoseOffsetModel model;
  const int n = input.num_frames();
  std::vector<int> seen;
  for (int f = 0; f < n; ++f)
    if (input.valid(f, column) && !bad_column[f]) seen.push_back(f);
  if (static_cast<int>(seen.size()) < kMinTrainingFrames) return model;
  std::vector<int> train;
  const std::size_t stride = (seen.size() + kMaxTrainingFrames - 1) / kMaxTrainingFrames;
  for (std::size_t i = 0; i < seen.size(); i += stride) train.push_back(seen[i]);
  const int t = static_cast<int>(train.size());
  // The joints whose local rotation the offset may depend on: the marker's own joint, its ancestors and
  // its descendants up to `reach` steps, the root's local rotation (the heading in the lab) left out.
  std::vector<int> joints;
  if (skeleton.joint(joint).parent >= 0) joints.push_back(joint);
  for (int up = skeleton.joint(joint).parent, step = 1; step <= reach && up >= 0 && skeleton.joint(up).parent >= 0;
       up = skeleton.joint(up).parent, ++step)
    joints.push_back(up);
  std::vector<int> level{joint};
  for (int step = 1; step <= reach; ++step) {
    std::vector<int> next;
    for (int q : level)
      for (int c : skeleton.children(q)) next.push_back(c);
    joints.insert(joints.end(), next.begin(), next.end());
    level = std::move(next);
  }
  if (joints.empty()) return model;
  const int p = 1 + 9 * static_cast<int>(joints.size());
  Eigen::MatrixXd a(t, p), b(t, 3);
  for (int i = 0; i < t; ++i) {
    const int f = train[static_cast<std::size_t>(i)];
    pose_features(skeleton, joints, reference.frame(f), a.row(i));
    b.row(i) = (joint_rotation[f].transpose() * (input.position(f, column) - rebuilt[f])).transpose();
  }
  // Ridge least squares on the rows [lo, hi) of the training frames.
  auto fit = [&](int lo, int hi) {
    const int rows = hi - lo;
    Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(p, p);
    normal.selfadjointView<Eigen::Lower>().rankUpdate(a.middleRows(lo, rows).transpose());
    normal.triangularView<Eigen::StrictlyUpper>() = normal.transpose();
    normal.diagonal().tail(p - 1).array() += ridge * rows;
    return Eigen::MatrixXd(normal.ldlt().solve(a.middleRows(lo, rows).transpose() * b.middleRows(lo, rows)));
  };
  // Validation in time, as a long gap asks of it: fitted on each half of the training frames, the model
  // must predict the other half within 1.5 times the squared error of that half's constant offset (what
  // the blend's borders give without it; a half has half the poses of the whole fit, hence the slack).
  // Short takes with many features and few poses (a 670-frame Qualisys take, an automatic subject with
  // many joints near the marker) overfit: there it made long gaps 3x worse (5.2 against 1.6 cm). With 1
  // instead of 1.5 HDM05's 202 frames lost too much (1.90 -> 1.96 cm), with 1.5 they keep 1.91.
  {
    const int half = t / 2;
    double model_ss = 0.0, constant_ss = 0.0;
    for (int part = 0; part < 2; ++part) {
      const int lo = part == 0 ? 0 : half, hi = part == 0 ? half : t;       // fitted on
      const int vlo = part == 0 ? half : 0, vhi = part == 0 ? t : half;     // predicted
      const Eigen::MatrixXd wp = fit(lo, hi);
      if (!wp.allFinite()) return model;
      const Eigen::RowVector3d mean_fit = b.middleRows(lo, hi - lo).colwise().mean();
      model_ss += (b.middleRows(vlo, vhi - vlo) - a.middleRows(vlo, vhi - vlo) * wp).squaredNorm();
      constant_ss += (b.middleRows(vlo, vhi - vlo).rowwise() - mean_fit).squaredNorm();
    }
    if (!(model_ss < 1.5 * constant_ss)) return model;
  }
  Eigen::MatrixXd w = fit(0, t);
  if (!w.allFinite()) return model;
  model.joints = std::move(joints);
  model.weights = std::move(w);
  model.mean = b.colwise().mean().transpose();
  for (int i = 0; i < t; ++i) model.cap = std::max(model.cap, (b.row(i).transpose() - model.mean).norm());
  return model;
}

bool correct_rebuilt_by_pose(const Skeleton& skeleton, const JointTrajectory& reference, int joint,
                             const std::vector<Eigen::Matrix3d>& joint_rotation, const MarkerTake& input, int column,
                             const std::vector<std::uint8_t>& bad_column, double ridge, int reach,
                             std::vector<Eigen::Vector3d>& rebuilt) {
  const PoseOffsetModel model =
      fit_pose_offset_model(skeleton, reference, joint, joint_rotation, input, column, bad_column, rebuilt, ridge, reach);
  if (model.empty()) return false;
  for (int f = 0; f < input.num_frames(); ++f)
    rebuilt[f] += joint_rotation[f] * model.local_offset(skeleton, reference.frame(f));
  return true;
}

bool check_fill_against_donors(const MarkerTake& unmarked, const std::vector<int>& candidates, RepairInterval& iv,
                               const IntervalFillOptions& options, MarkerTake& out, const std::vector<int>* joint_of_column) {
  const int n = unmarked.num_frames();
  const int c = iv.marker;
  if (iv.first < 1 || iv.last > n - 2 || !unmarked.valid(iv.first - 1, c) || !unmarked.valid(iv.last + 1, c)) return false;
  if (unmarked.rate > 0 && iv.last - iv.first + 1 > options.donor_check_max_s * unmarked.rate) return false;
  // Three or more near-rigid neighbours: the rigid body they form places the marker. A fill that strays
  // from it by more than the bar and by more than three times the rigid fill's own error on the spans
  // beside the interval (cross-validation where the marker and they were seen) followed the
  // reference's error. With one or two neighbours nothing is checked: the pattern fill from the
  // steadiest one, which this check used to try there, measured worse on the suite (docs/notes/repair-experiments.md).
  const std::vector<int> donors = near_rigid_donors(unmarked, c, iv.first, iv.last, candidates, options);
  if (donors.size() < 3) return false;
  // The neighbours are in view through the interval: if they do not stay a rigid body there themselves
  // (a knee's neighbours on thigh and shin while the knee bends), the rigid fill from them is no check.
  if (options.donor_check_max_spread_m > 0 && donor_spread(unmarked, donors, iv.first, iv.last) > options.donor_check_max_spread_m)
    return false;
  FillOptions fo;
  fo.donor_window_frames = options.donor_window_frames;
  fo.donors = donors;
  const SpanFill rigid = fill_span(unmarked, c, iv.first, iv.last, FillMethod::kRigid, fo);
  if (!rigid.filled) return false;
  double deviation = 0;
  for (int f = iv.first; f <= iv.last; ++f) deviation += (out.position(f, c) - rigid.positions[f - iv.first]).norm();
  deviation /= iv.last - iv.first + 1;
  if (deviation <= options.donor_check_m) return false;
  // Neighbours on the marker's own bone are rigid with it whatever the limb does; others may only have
  // kept still with it around the interval (donor_check_max_deviation_m).
  bool same_bone = joint_of_column != nullptr;
  for (int d : donors) same_bone = same_bone && (*joint_of_column)[d] == (*joint_of_column)[c];
  if (iv.reason == IntervalReason::kMissing && options.donor_check_max_deviation_m > 0 && !same_bone &&
      deviation > options.donor_check_max_deviation_m)
    return false;
  // Where no span as long as the interval fits beside it (a short take, other gaps nearby), shorter
  // ones: the rigid fill's error hardly grows with the span, unlike an interpolation's.
  double error = fill_validation_error(unmarked, c, iv.first, iv.last, FillMethod::kRigid, fo);
  double farthest = 0;  // of the neighbours from the marker, at the frame before the interval
  for (int d : donors) farthest = std::max(farthest, (unmarked.position(iv.first - 1, d) - unmarked.position(iv.first - 1, c)).norm());
  const bool short_spans = options.donor_check_min_validation_frames > 0 &&
                           (options.donor_check_short_span_max_distance_m <= 0 ||
                            farthest <= options.donor_check_short_span_max_distance_m);
  for (int len = (iv.last - iv.first + 1) / 2; error < 0 && short_spans && len >= options.donor_check_min_validation_frames;
       len /= 2) {
    // Spans as long as the first / last len frames of the interval: the one before it / after it.
    const double before = fill_validation_error(unmarked, c, iv.first, iv.first + len - 1, FillMethod::kRigid, fo);
    const double after = fill_validation_error(unmarked, c, iv.last - len + 1, iv.last, FillMethod::kRigid, fo);
    error = before >= 0 && after >= 0 ? 0.5 * (before + after) : std::max(before, after);
  }
  if (error < 0 || 3 * error >= deviation) return false;
  for (int f = iv.first; f <= iv.last; ++f) out.set(f, c, rigid.positions[f - iv.first]);
  iv.fill = fill_method_name(FillMethod::kRigid);
  return true;
}

// Limb check (IntervalFillOptions::limb_check): an interval of a marker whose whole limb was out of view
// (no marker of its joints or below them seen throughout) has a reference that only bridged the limb's
// two observed poses (interpolate_unobserved_joints). That bridge, the pattern / rigid fills from the
// markers still in view, the marker's own spline and the PCA fill are tried on equally long spans before
// and after (the nearest where the marker was seen, up to limb_check_search lengths out), with the same
// markers hidden; the best fill replaces the kinematic one when it validates clearly better there
// (PCA: limb_check_pca_factor). Returns true when it did.
// The limb check's PCA candidate decomposes the frames within this many interval lengths plus frames of
// it (as the robust reference's hidden-marker fills do, RobustSolveOptions::hidden_fill_pca_window_*).
constexpr int kPcaWindowLengths = 4;
constexpr int kPcaWindowFrames = 120;

bool check_unobserved_limb(const Subject& subject, const JointTrajectory& reference, const MarkerTake& unmarked,
                           const std::vector<int>& take_column, int k, RepairInterval& iv,
                           const IntervalFillOptions& options, const std::vector<int>& root_markers,
                           int root_min_markers, MarkerTake& out) {
  const int n = unmarked.num_frames();
  const int m = subject.layout.num_markers();
  const int nj = subject.skeleton.num_joints();
  const int c = iv.marker;
  const int length = iv.last - iv.first + 1;
  if (iv.first < 1 || iv.last > n - 2 || !unmarked.valid(iv.first - 1, c) || !unmarked.valid(iv.last + 1, c)) return false;
  if (unmarked.rate > 0 && length > options.donor_check_max_s * unmarked.rate) return false;
  // Which markers were out of view at each frame of the interval (that pattern is replayed on the spans
  // beside it), and in how many frames no marker on marker k's joints or below them was in view.
  std::vector<std::uint8_t> hidden(static_cast<std::size_t>(length) * m, 1), never_hidden(static_cast<std::size_t>(m), 1);
  // And in how many frames fewer than root_min_markers of the root's own markers (root_markers, layout
  // indices) were in view.
  int unseen_frames = 0, root_hidden_frames = 0;
  std::vector<std::uint8_t> seen(static_cast<std::size_t>(nj));
  for (int i = 0; i < length; ++i) {
    std::fill(seen.begin(), seen.end(), 0);
    for (int q = 0; q < m; ++q) {
      const int col = take_column[q];
      const bool in_view = col >= 0 && unmarked.valid(iv.first + i, col);
      hidden[static_cast<std::size_t>(i) * m + q] = !in_view;
      if (!in_view) never_hidden[q] = 0;
      if (in_view && q != k)
        for (const auto& a : subject.layout.markers[q].attachments) seen[a.joint] = 1;
    }
    for (int j = nj - 1; j > 0; --j)
      if (seen[j]) seen[subject.skeleton.joint(j).parent] = 1;
    bool any = false;
    for (const auto& a : subject.layout.markers[k].attachments) any = any || seen[a.joint];
    unseen_frames += !any;
    int root_seen = 0;
    for (int q : root_markers) root_seen += !hidden[static_cast<std::size_t>(i) * m + q];
    root_hidden_frames += root_seen < root_min_markers;
  }
  // The reference saw the limb most of the time: the bridge does not model it (the donor check's
  // business), unless the interval is short, where the marker's own spline or a donor fill often beats a
  // reference that sits a few cm off the path (limb_check_any_view_max_s).
  const bool short_interval = unmarked.rate > 0 && length <= options.limb_check_any_view_max_s * unmarked.rate;
  if (2 * unseen_frames < length && !short_interval) return false;
  FillOptions fo;
  fo.donor_window_frames = options.donor_window_frames;
  for (int q = 0; q < m; ++q)
    if (never_hidden[q] && take_column[q] >= 0 && take_column[q] != c) fo.donors.push_back(take_column[q]);
  if (fo.donors.empty()) return false;

  // Candidates: the donor fills from the markers in view, and the marker's own spline through the
  // interval (with the whole chain above a limb out of view, e.g. a lower body hidden for half a second,
  // the bridge hangs the limb from a guessed pelvis; the marker's own smooth path is often closer).
  constexpr int kCandidates = 3;
  const FillMethod methods[kCandidates] = {FillMethod::kPattern, FillMethod::kRigid, FillMethod::kSpline};
  double err_bridge = 0, err_fill[kCandidates] = {0, 0, 0};
  int count = 0, fill_count[kCandidates] = {0, 0, 0};
  std::vector<Eigen::Vector3d> skinned(static_cast<std::size_t>(m));
  for (int side = 0; side < 2; ++side) {
    const int a = validation_span_start(unmarked, c, iv.first, iv.last, side, options.limb_check_search);
    if (a < 0) continue;
    const int b = a + length - 1;
    // The bridge on [a, b]: the reference's poses from a - 1 to b + 1 with the hidden markers unused inside.
    JointTrajectory window;
    window.num_frames = length + 2;
    window.num_joints = nj;
    window.globals.assign(reference.frame(a - 1), reference.frame(b + 1) + nj);
    std::vector<std::uint8_t> used(static_cast<std::size_t>(window.num_frames) * m, 0);
    for (int f = a - 1; f <= b + 1; ++f)
      for (int q = 0; q < m; ++q) {
        const int col = take_column[q];
        const bool inside = f >= a && f <= b;
        used[static_cast<std::size_t>(f - a + 1) * m + q] =
            col >= 0 && unmarked.valid(f, col) && !(inside && hidden[static_cast<std::size_t>(f - a) * m + q]);
      }
    interpolate_unobserved_joints(subject, used, window);
    auto rebuilt_k = [&](int f) {
      skin_markers(subject, window.frame(f - a + 1), skinned.data());
      return skinned[k];
    };
    const Eigen::Vector3d p0 = rebuilt_k(a - 1) - unmarked.position(a - 1, c);
    const Eigen::Vector3d p1 = rebuilt_k(b + 1) - unmarked.position(b + 1, c);
    for (int f = a; f <= b; ++f) {
      const Eigen::Vector3d est = rebuilt_k(f) - hermite(BlendKind::kCubic, f - a + 1, length + 1, p0, Eigen::Vector3d::Zero(),
                                                        p1, Eigen::Vector3d::Zero());
      err_bridge += (est - unmarked.position(f, c)).norm();
    }
    count += length;
    for (int t = 0; t < kCandidates; ++t) {
      const SpanFill trial = fill_span(unmarked, c, a, b, methods[t], fo);
      if (!trial.filled) continue;
      for (int f = a; f <= b; ++f) err_fill[t] += (trial.positions[f - a] - unmarked.position(f, c)).norm();
      fill_count[t] += length;
    }
  }
  if (count == 0) return false;
  // PCA from every marker in view, on the same spans (validation_span_start) with the occlusion replayed.
  FillOptions pca;
  pca.pca_span_window_frames = kPcaWindowLengths * length + kPcaWindowFrames;
  const double pca_error = options.limb_check_pca_factor > 0
                               ? fill_validation_error(unmarked, c, iv.first, iv.last, FillMethod::kPca, pca,
                                                       options.limb_check_search, true)
                               : -1.0;
  err_bridge /= count;
  // With the pelvis out of view too the reference guessed the root inside the interval, but it saw it
  // on the spans beside it: there the bridge validates better than it was made.
  if (2 * root_hidden_frames >= length) err_bridge *= options.limb_check_hidden_root_factor;
  int best = -1;
  double best_error = options.limb_check_factor * err_bridge;
  for (int t = 0; t < kCandidates; ++t) {
    if (fill_count[t] != count) continue;  // validated on fewer spans than the bridge: not comparable
    const double e = err_fill[t] / fill_count[t];
    if (e < best_error) best_error = e, best = t;
  }
  if (pca_error >= 0 && pca_error < options.limb_check_pca_factor * best_error) {
    const SpanFill fill = fill_span(unmarked, c, iv.first, iv.last, FillMethod::kPca, pca);
    if (fill.filled) {
      for (int f = iv.first; f <= iv.last; ++f) out.set(f, c, fill.positions[f - iv.first]);
      iv.fill = fill_method_name(FillMethod::kPca);
      return true;
    }
  }
  if (best < 0) return false;
  const SpanFill fill = fill_span(unmarked, c, iv.first, iv.last, methods[best], fo);
  if (!fill.filled) return false;
  for (int f = iv.first; f <= iv.last; ++f) out.set(f, c, fill.positions[f - iv.first]);
  iv.fill = fill_method_name(methods[best]);
  return true;
}

RepairResult repair_take(const Subject& subject, const MarkerTake& take, const RepairOptions& options,
                         const KinematicReference* reference, const Motion* user_solve) {
  const auto t_start = Clock::now();
  subject.validate();
  options.ordinary_solve.validate();
  if (options.fill.padding_frames < 0 || options.fill.merge_gap_frames < 0 || options.fill.search_window < 0 ||
      options.fill.limb_check_search < 0 || !(options.fill.max_velocity_offset_m_per_s >= 0) ||
      !(options.fill.limb_check_hidden_root_factor >= 0) || !(options.fill.limb_check_any_view_max_s >= 0) ||
      !(options.fill.donor_check_max_deviation_m >= 0) || !(options.fill.donor_check_max_spread_m >= 0) ||
      options.fill.donor_check_min_validation_frames < 0 || !(options.fill.donor_check_short_span_max_distance_m >= 0) ||
      !(options.fill.limb_check_pca_factor >= 0) || !(options.fill.pose_offset_ridge >= 0) ||
      options.fill.pose_offset_reach < 0 || options.fill.body_fit_min_markers < 0 ||
      !(options.fill.body_fit_max_residual_m >= 0)) {
    throw Error("repair: padding, merge gap, search window, velocity clamp, the limb check's search, factors and "
                "interval length, the pose offsets' ridge and reach, the donor check's deviation cap, spread bar, validation length and "
                "neighbour distance and the own-body alignment's markers and residual must be >= 0");
  }
  if (options.refine_passes < 0 || options.refill_passes < 0 || options.refill_min_frames < 0 ||
      !(options.refill_tolerance >= 0) || !std::isfinite(options.refill_tolerance))
    throw Error("repair: the refine and refill passes, the refill's shortest interval and its tolerance must be >= 0");
  const int n = take.num_frames();
  const int m = subject.layout.num_markers();
  const Skeleton& skeleton = subject.skeleton;
  const int j = skeleton.num_joints();

  MatchOptions mo;
  mo.allow_missing = true;
  const MarkerMatch match = match_markers(subject.layout, take, mo);
  if (static_cast<int>(match.missing.size()) == m) {
    throw Error(fmt::format("repair: none of the subject's {} markers is in the take ({})", m,
                            match.describe(subject.layout, take.labels)));
  }
  // The columns the repair may change (only_markers / exclude_markers); an unknown label is an error.
  std::vector<std::uint8_t> may_change(static_cast<std::size_t>(take.num_markers()), options.only_markers.empty());
  {
    auto columns_of = [&](const std::string& label) {
      std::vector<int> found;
      for (int c = 0; c < take.num_markers(); ++c)
        if (take.labels[c] == label || strip_subject_prefix(take.labels[c]) == label) found.push_back(c);
      if (found.empty())
        throw Error(fmt::format("repair: marker \"{}\" (--markers / --exclude) is not in the take", label));
      return found;
    };
    for (const auto& label : options.only_markers)
      for (int c : columns_of(label)) may_change[c] = 1;
    for (const auto& label : options.exclude_markers)
      for (int c : columns_of(label)) may_change[c] = 0;
  }
  RepairResult result;
  // Unused duplicates of a layout marker are left as they are too.
  result.untouched_markers = static_cast<int>(match.extra.size() + match.duplicates.size());
  for (int k : match.missing) result.missing_layout_markers.push_back(subject.layout.markers[k].label);
  // Take column -> layout marker (-1: not in the layout).
  std::vector<int> layout_of_column(static_cast<std::size_t>(take.num_markers()), -1);
  for (int k = 0; k < m; ++k)
    if (match.take_column[k] >= 0) layout_of_column[match.take_column[k]] = k;

  // Y: the ordinary solve.
  auto t0 = Clock::now();
  SolveOptions plain = options.ordinary_solve;
  plain.num_threads = options.num_threads;
  plain.allow_missing_markers = true;
  // Progress: frames solved over every solve of the repair (RepairOptions::progress).
  ProgressParts progress(options.progress, static_cast<std::int64_t>(n) *
                                               (2 + options.refine_passes + options.refill_passes + (options.final_solve ? 1 : 0)));
  plain.progress = progress.next(n);
  JointTrajectory ordinary;
  {
    SolveResult y = solve_take(subject, take, plain);
    result.input_solve = y.summary;
    if (user_solve != nullptr) {
      if (user_solve->num_frames != n || user_solve->num_channels != skeleton.num_channels()) {
        throw Error(fmt::format("repair: the given solve has {} frames x {} channels, the take and subject need "
                                "{} x {}",
                                user_solve->num_frames, user_solve->num_channels, n, skeleton.num_channels()));
      }
      ordinary = joint_trajectory(skeleton, *user_solve);
    } else {
      ordinary = joint_trajectory(skeleton, y.motion);
    }
  }
  result.seconds.ordinary_solve = since(t0);

  // Ŷ and X̂.
  t0 = Clock::now();
  RobustSolveOptions robust_options = options.robust;
  robust_options.solve.progress = progress.next(n);
  const RobustSolveReference default_reference(robust_options);
  if (reference == nullptr) reference = &default_reference;
  result.reference_name = reference->name();
  std::vector<std::uint8_t> rejected;
  Motion robust_channels;
  JointTrajectory robust =
      reference->solve(subject, take, match, &ordinary, options.num_threads, &rejected, &robust_channels);
  if (robust.num_frames != n || robust.num_joints != j) throw Error("repair: the reference returned the wrong size");
  // The robust solve gives its joint channels; the solves below start from them (the neural reference
  // gives none: no refinement, no refill, and a final solve from cold starts).
  const bool has_channels = robust_channels.num_frames == n && robust_channels.num_channels == skeleton.num_channels();
  result.seconds.reference = since(t0);
  t0 = Clock::now();
  std::vector<Eigen::Vector3d> rebuilt(static_cast<std::size_t>(n) * m);  // frame-major, layout order
  auto rebuild = [&] {
    for (int f = 0; f < n; ++f) skin_markers(subject, robust.frame(f), rebuilt.data() + static_cast<std::size_t>(f) * m);
  };
  rebuild();
  result.seconds.rebuild = since(t0);
  // The reference solved again from `markers` (take columns), each frame from its own pose, with the
  // reference's solve settings and smoothing (the refinement and refill passes).
  auto solve_reference_again = [&](const MarkerTake& markers, double tolerance) {
    SolveOptions so = options.robust.solve;
    so.num_threads = options.num_threads;
    so.allow_missing_markers = true;
    so.step_tolerance = std::max(so.step_tolerance, tolerance);
    so.cost_tolerance = std::max(so.cost_tolerance, tolerance);
    so.progress = progress.next(n);
    SolveResult again = solve_take(subject, markers, so, &robust_channels);
    robust = joint_trajectory(skeleton, again.motion);
    smooth_trajectory(robust, options.robust.smoothing_window);
    robust_channels = std::move(again.motion);
    rebuild();
  };

  // Detection (Algorithm 1 + missing + far-from-reference).
  t0 = Clock::now();
  const DetectOptions& d = options.detect;
  std::vector<std::uint8_t> joint_used(static_cast<std::size_t>(j), 0);
  for (const auto& mk : subject.layout.markers)
    for (const auto& a : mk.attachments) joint_used[a.joint] = 1;
  const double pos_bar = d.joint_position_threshold_m / subject.lab.scale;  // skeleton units
  const double rot_bar = d.joint_rotation_threshold_deg * std::numbers::pi / 180.0;
  std::vector<std::uint8_t> bad(static_cast<std::size_t>(n) * m, 0), reason(bad.size(), 0), observed(bad.size(), 0);
  std::vector<double> distance_bar(static_cast<std::size_t>(m), d.marker_distance_threshold_m);
  MarkerTake relabelled_take;
  const MarkerTake* x = &take;  // the input, or the input with swapped samples given back to their labels
  std::vector<std::uint8_t> relabelled;  // frame-major per layout marker: 1 where a swapped sample came back
  std::vector<std::uint8_t> path_swapped;  // and 1 where the path test gave back a span (both labels)
  long path_moved = 0;
  auto detect = [&] {
    const MarkerTake& take = *x;
    std::vector<std::uint8_t> joint_bad(static_cast<std::size_t>(n) * j, 0);
    for (int f = 0; f < n; ++f) {
      const RigidTransform* y = ordinary.frame(f);
      const RigidTransform* yh = robust.frame(f);
      for (int i = 0; i < j; ++i) {
        if (!joint_used[i]) continue;
        joint_bad[static_cast<std::size_t>(f) * j + i] =
            (yh[i].translation - y[i].translation).norm() >= pos_bar || rotation_angle(yh[i].rotation, y[i].rotation) >= rot_bar;
      }
    }
    std::fill(distance_bar.begin(), distance_bar.end(), d.marker_distance_threshold_m);
    {
      std::vector<double> dist;
      for (int k = 0; k < m; ++k) {
        const int c = match.take_column[k];
        if (c < 0) continue;
        dist.clear();
        for (int f = 0; f < n; ++f)
          if (take.valid(f, c)) dist.push_back((take.position(f, c) - rebuilt[static_cast<std::size_t>(f) * m + k]).norm());
        if (dist.empty()) continue;
        auto mid = dist.begin() + static_cast<std::ptrdiff_t>(dist.size() / 2);
        std::nth_element(dist.begin(), mid, dist.end());
        distance_bar[k] = std::max(d.marker_distance_threshold_m, d.marker_distance_factor * *mid);
      }
    }
    for (int f = 0; f < n; ++f) {
      for (int k = 0; k < m; ++k) {
        const int c = match.take_column[k];
        if (c < 0) continue;
        const std::size_t i = static_cast<std::size_t>(f) * m + k;
        observed[i] = take.valid(f, c);
        if (!observed[i]) {
          bad[i] = 1;
          reason[i] = static_cast<std::uint8_t>(IntervalReason::kMissing);
          continue;
        }
        if (options.gaps_only) continue;  // observed samples are never changed
        // A sample given back to its label (a swap) is judged by its distance alone: the reference's outlier
        // test and the ordinary solve's disagreement there came from the swap itself.
        const bool given_back = !relabelled.empty() && relabelled[i];
        if ((take.position(f, c) - rebuilt[i]).norm() >= distance_bar[k] ||
            (!given_back && d.mark_outliers && !rejected.empty() && rejected[i])) {
          bad[i] = 1;
          reason[i] = static_cast<std::uint8_t>(IntervalReason::kFarFromReference);
          continue;
        }
        if (given_back) continue;
        for (const auto& a : subject.layout.markers[k].attachments) {
          if (joint_bad[static_cast<std::size_t>(f) * j + a.joint]) {
            bad[i] = 1;
            reason[i] = static_cast<std::uint8_t>(IntervalReason::kJointDisagreement);
            break;
          }
        }
      }
    }
  };
  detect();
  // Relabelling: in each frame, an observed sample found far from its own rebuilt marker but close to the
  // rebuilt position of another marker that is itself marked (missing or far) is that marker's sample
  // (a label swap): it is given back, nearest pairs first, and detection runs again on the relabelled take.
  if (options.detect.relabel_swaps && !options.gaps_only) {
    relabelled_take = take;
    relabelled.assign(static_cast<std::size_t>(n) * m, 0);
    long moved = 0;
    struct Candidate {
      double distance;
      int from, to;
    };
    std::vector<Candidate> candidates;
    std::vector<std::uint8_t> used_from(static_cast<std::size_t>(m)), used_to(static_cast<std::size_t>(m));
    const auto far = static_cast<std::uint8_t>(IntervalReason::kFarFromReference);
    const auto missing = static_cast<std::uint8_t>(IntervalReason::kMissing);
    // First the spans where two labels traded places by their paths and the model found one of them far:
    // both samples are given back over the whole span (the per-frame test below sees only the far one).
    path_swapped.assign(static_cast<std::size_t>(n) * m, 0);
    if (d.path_swap_min_far_fraction <= 1.0) {
      for (const PathSwap& s : find_path_swaps(take, match.take_column, take.rate, d.path_swap)) {
        const int ka = layout_of_column[s.a], kb = layout_of_column[s.b];
        int far_frames = 0;
        for (int f = s.first; f <= s.last; ++f) {
          const std::size_t row = static_cast<std::size_t>(f) * m;
          far_frames += (bad[row + ka] && reason[row + ka] == far) || (bad[row + kb] && reason[row + kb] == far);
        }
        if (far_frames < d.path_swap_min_far_fraction * (s.last - s.first + 1)) continue;
        for (int f = s.first; f <= s.last; ++f) {
          const std::size_t row = static_cast<std::size_t>(f) * m;
          const bool seen_a = take.valid(f, s.a), seen_b = take.valid(f, s.b);
          if (seen_b) relabelled_take.set(f, s.a, take.position(f, s.b));
          else relabelled_take.set_valid(f, s.a, false);
          if (seen_a) relabelled_take.set(f, s.b, take.position(f, s.a));
          else relabelled_take.set_valid(f, s.b, false);
          relabelled[row + ka] = seen_b;
          relabelled[row + kb] = seen_a;
          path_swapped[row + ka] = path_swapped[row + kb] = 1;
          moved += seen_a + seen_b;
          path_moved += seen_a + seen_b;
        }
      }
    }
    for (int f = 0; f < n; ++f) {
      const std::size_t row = static_cast<std::size_t>(f) * m;
      candidates.clear();
      for (int a = 0; a < m; ++a) {
        if (!bad[row + a] || reason[row + a] != far || path_swapped[row + a]) continue;
        const Eigen::Vector3d& o = take.position(f, match.take_column[a]);
        const double own = (o - rebuilt[row + a]).norm();
        for (int b = 0; b < m; ++b) {
          if (b == a || match.take_column[b] < 0 || path_swapped[row + b] || !bad[row + b] ||
              (reason[row + b] != far && reason[row + b] != missing))
            continue;
          const double dist = (o - rebuilt[row + b]).norm();
          if (dist < distance_bar[b] && dist < 0.5 * own) candidates.push_back({dist, a, b});
        }
      }
      if (candidates.empty()) continue;
      std::sort(candidates.begin(), candidates.end(), [](const Candidate& p, const Candidate& q) {
        return p.distance != q.distance ? p.distance < q.distance : (p.from != q.from ? p.from < q.from : p.to < q.to);
      });
      std::fill(used_from.begin(), used_from.end(), 0);
      std::fill(used_to.begin(), used_to.end(), 0);
      for (const Candidate& c : candidates) {
        if (used_from[c.from] || used_to[c.to]) continue;
        used_from[c.from] = used_to[c.to] = 1;
        relabelled_take.set(f, match.take_column[c.to], take.position(f, match.take_column[c.from]));
        relabelled[row + c.to] = 1;
        ++moved;
      }
      for (int a = 0; a < m; ++a)  // gave its sample away and got none back: now missing
        if (used_from[a] && !used_to[a]) relabelled_take.set_valid(f, match.take_column[a], false);
    }
    if (moved > 0) {
      x = &relabelled_take;
      std::fill(bad.begin(), bad.end(), 0);
      std::fill(reason.begin(), reason.end(), 0);
      detect();
    }
  }
  // Refinement: the reference solved again without the samples found missing, far or rejected (from its
  // own pose of each frame), and detection repeated with it. The first robust solve still had to resist
  // every bad marker at once; a marker swapped with a neighbour can pass the distance test and pull it.
  // The spans the path test gave back: the reference was solved with the swap there, and its distance
  // test would keep the swapped marker out for good. It is solved again on the frames where a given-back
  // sample is still found far (with a margin of the smoothing window), each from its own pose, from the
  // relabelled take without the samples still found bad outside the spans; everywhere else it stays as
  // it was (a re-solve of the whole take, or of whole spans, loses what the reference did for gaps:
  // measured in docs/notes/repair-experiments.md).
  const auto far = static_cast<std::uint8_t>(IntervalReason::kFarFromReference);
  if (path_moved > 0 && has_channels) {
    const int margin = std::max(3, options.robust.smoothing_window);
    std::vector<std::uint8_t> in_span(static_cast<std::size_t>(n), 0);
    std::vector<std::uint8_t> far_in_span(static_cast<std::size_t>(n), 0);  // frames the old reference fails
    for (int f = 0; f < n; ++f)
      for (int k = 0; k < m; ++k) {
        const std::size_t i = static_cast<std::size_t>(f) * m + k;
        far_in_span[f] = far_in_span[f] || (path_swapped[i] && bad[i] && reason[i] == far);
      }
    for (int f = 0; f < n; ++f)
      if (far_in_span[f])
        for (int g = std::max(0, f - margin); g <= std::min(n - 1, f + margin); ++g) in_span[g] = 1;
    // Only the joints the swapped markers hang on, and those below them, take the new solve: the rest of
    // the body keeps the reference's own handling of its gaps (priors, hidden fills, bridges).
    std::vector<std::uint8_t> resolved_joint(static_cast<std::size_t>(j), 0);
    for (int k = 0; k < m; ++k) {
      bool swapped = false;
      for (int f = 0; f < n && !swapped; ++f) swapped = path_swapped[static_cast<std::size_t>(f) * m + k];
      if (swapped)
        for (const auto& att : subject.layout.markers[k].attachments) resolved_joint[att.joint] = 1;
    }
    for (int i = 1; i < j; ++i)
      if (resolved_joint[skeleton.joint(i).parent]) resolved_joint[i] = 1;
    SolveOptions so = options.robust.solve;
    so.num_threads = options.num_threads;
    so.allow_missing_markers = true;
    const int nc = skeleton.num_channels();
    for (int a = 0; a < n;) {
      if (!in_span[a]) {
        ++a;
        continue;
      }
      int b = a;
      while (b + 1 < n && in_span[b + 1]) ++b;
      const int len = b - a + 1;
      MarkerTake window(len, x->num_markers());
      window.labels = x->labels;
      window.rate = x->rate;
      Motion start(len, nc, robust_channels.frame_time);
      for (int f = a; f <= b; ++f) {
        std::copy(robust_channels.frame(f), robust_channels.frame(f) + nc, start.frame(f - a));
        for (int c = 0; c < x->num_markers(); ++c)
          if (x->valid(f, c)) window.set(f - a, c, x->position(f, c));
        for (int k = 0; k < m; ++k) {
          const std::size_t i = static_cast<std::size_t>(f) * m + k;
          if (bad[i] && reason[i] != static_cast<std::uint8_t>(IntervalReason::kJointDisagreement) && !path_swapped[i])
            window.set_valid(f - a, match.take_column[k], false);
        }
      }
      SolveResult again = solve_take(subject, window, so, &start);
      JointTrajectory solved = joint_trajectory(skeleton, again.motion);
      smooth_trajectory(solved, options.robust.smoothing_window);
      for (int f = a; f <= b; ++f)
        for (int i = 0; i < j; ++i) {
          if (!resolved_joint[i]) continue;
          robust.frame(f)[i] = solved.frame(f - a)[i];
          const int c0 = skeleton.joint(i).first_channel;
          std::copy(again.motion.frame(f - a) + c0, again.motion.frame(f - a) + c0 + skeleton.joint(i).num_channels(),
                    robust_channels.frame(f) + c0);
        }
      a = b + 1;
    }
    rebuild();
    std::fill(bad.begin(), bad.end(), 0);
    std::fill(reason.begin(), reason.end(), 0);
    detect();
  }
  for (int pass = 0; pass < options.refine_passes && has_channels; ++pass) {
    MarkerTake cleaned = *x;
    for (int f = 0; f < n; ++f)
      for (int k = 0; k < m; ++k) {
        const std::size_t i = static_cast<std::size_t>(f) * m + k;
        // A span the path test gave back stays in: the reference was solved with the swap and sits wrong
        // there, so its distance test alone would keep the swapped marker out for good.
        const bool given_back_span = !path_swapped.empty() && path_swapped[i] && relabelled[i];
        if (bad[i] && reason[i] != static_cast<std::uint8_t>(IntervalReason::kJointDisagreement) && !given_back_span)
          cleaned.set_valid(f, match.take_column[k], false);
      }
    solve_reference_again(cleaned, 0.0);
    std::fill(bad.begin(), bad.end(), 0);
    std::fill(reason.begin(), reason.end(), 0);
    detect();
  }
  {
    IntervalFillOptions runs = options.fill;
    if (options.gaps_only) runs.padding_frames = runs.merge_gap_frames = 0;  // no interval covers a seen frame
    result.intervals = make_intervals(bad, reason, observed, n, match.take_column, runs);
  }
  // Markers the user keeps out of the repair: no intervals (restored bit for bit below).
  if (std::find(may_change.begin(), may_change.end(), 0) != may_change.end()) {
    std::vector<RepairInterval> kept;
    for (RepairInterval& iv : result.intervals)
      if (may_change[static_cast<std::size_t>(iv.marker)]) kept.push_back(iv);
    result.intervals = std::move(kept);
  }
  // Gaps too long to fill (RepairOptions::max_gap_*): left missing, listed apart.
  {
    long limit = options.max_gap_frames > 0 ? options.max_gap_frames : 0;
    if (options.max_gap_s > 0 && take.rate > 0) {
      const long by_time = std::max(1L, std::lround(options.max_gap_s * take.rate));
      limit = limit > 0 ? std::min(limit, by_time) : by_time;
    }
    if (limit > 0) {
      std::vector<RepairInterval> kept;
      for (RepairInterval& iv : result.intervals)
        (iv.reason == IntervalReason::kMissing && iv.frames_missing > limit ? result.left_gaps : kept).push_back(iv);
      result.intervals = std::move(kept);
    }
  }
  result.seconds.detect = since(t0);

  // Filling (Algorithm 2), then the refill passes (RepairOptions::refill_passes).
  t0 = Clock::now();
  std::vector<Eigen::Vector3d> rebuilt_column(static_cast<std::size_t>(n));
  std::vector<std::uint8_t> bad_column(static_cast<std::size_t>(n));
  // The reference's rotation of each marker's main joint, in lab axes (IntervalFillOptions::blend_in_joint_frame).
  std::vector<Eigen::Matrix3d> rotation_column;
  const bool pose_offsets = options.fill.pose_offset_ridge > 0 && options.fill.blend != BlendKind::kNone;
  if (options.fill.blend_in_joint_frame) rotation_column.resize(static_cast<std::size_t>(n));
  const std::vector<int> main_joint = subject.layout.main_joints();
  // The donor check works on the input without its marked samples (no donor carries a swap or a spike).
  MarkerTake unmarked;
  std::vector<int> layout_columns;
  std::vector<int> joint_of_column;  // main joint of each take column (-1: not in the layout)
  std::vector<int> root_markers;  // the root's own layout markers (the limb check's hidden-pelvis rule)
  if (options.fill.donor_check_m > 0 || options.fill.limb_check_factor > 0) {
    unmarked = *x;
    for (int f = 0; f < n; ++f)
      for (int k = 0; k < m; ++k)
        if (match.take_column[k] >= 0 && bad[static_cast<std::size_t>(f) * m + k]) unmarked.set_valid(f, match.take_column[k], false);
    joint_of_column.assign(static_cast<std::size_t>(x->num_markers()), -1);
    for (int k = 0; k < m; ++k) {
      if (match.take_column[k] >= 0) {
        layout_columns.push_back(match.take_column[k]);
        joint_of_column[match.take_column[k]] = main_joint[k];
      }
      if (main_joint[k] == 0) root_markers.push_back(k);
    }
  }
  // One marker's columns of X̂, the marks and its main joint's rotation.
  auto load_column = [&](int k, std::vector<Eigen::Vector3d>& rebuilt_k, std::vector<std::uint8_t>& bad_k,
                         std::vector<Eigen::Matrix3d>& rotation_k) {
    for (int f = 0; f < n; ++f) {
      rebuilt_k[f] = rebuilt[static_cast<std::size_t>(f) * m + k];
      bad_k[f] = bad[static_cast<std::size_t>(f) * m + k];
      if (!rotation_k.empty()) rotation_k[f] = subject.lab.rotation * robust.frame(f)[main_joint[k]].rotation;
    }
  };
  // A refill pass fills again only the intervals this long; the others keep the previous pass's fill.
  auto refilled = [&](const RepairInterval& iv) { return iv.last - iv.first + 1 >= options.refill_min_frames; };
  const std::vector<RepairInterval> detected = result.intervals;
  int passes = 1;
  if (options.fill.blend != BlendKind::kNone && has_channels && std::any_of(detected.begin(), detected.end(), refilled))
    passes += options.refill_passes;
  result.refill_passes = passes - 1;
  MarkerTake previous;  // the previous pass's output and intervals
  std::vector<RepairInterval> previous_intervals;
  for (int pass = 0; pass < passes; ++pass) {
    if (pass > 0) {
      const auto t1 = Clock::now();
      solve_reference_again(result.repaired, options.refill_tolerance);
      result.seconds.refill_solve += since(t1);
      previous = std::move(result.repaired);
      previous_intervals = std::move(result.intervals);
      result.intervals = detected;
    }
    result.repaired = *x;
    // The pose-dependent offsets of every marker with an interval to fill, fitted in parallel (the models
    // are small; each is applied to its marker's X̂ column as the loop below reaches it).
    std::vector<PoseOffsetModel> pose_models(static_cast<std::size_t>(m));
    if (pose_offsets) {
      std::vector<int> with_intervals;
      for (const auto& iv : result.intervals)
        if ((pass == 0 || refilled(iv)) && (with_intervals.empty() || with_intervals.back() != layout_of_column[iv.marker]))
          with_intervals.push_back(layout_of_column[iv.marker]);
      tbb::task_arena arena(options.num_threads > 0 ? options.num_threads : tbb::task_arena::automatic);
      arena.execute([&] {
        tbb::parallel_for(0, static_cast<int>(with_intervals.size()), [&](int i) {
          const int k = with_intervals[static_cast<std::size_t>(i)];
          std::vector<Eigen::Vector3d> rebuilt_k(static_cast<std::size_t>(n));
          std::vector<std::uint8_t> bad_k(static_cast<std::size_t>(n));
          std::vector<Eigen::Matrix3d> rotation_k(static_cast<std::size_t>(n));
          load_column(k, rebuilt_k, bad_k, rotation_k);
          pose_models[static_cast<std::size_t>(k)] =
              fit_pose_offset_model(skeleton, robust, main_joint[k], rotation_k, *x, match.take_column[k], bad_k, rebuilt_k,
                                    options.fill.pose_offset_ridge, options.fill.pose_offset_reach);
        });
      });
    }
    int current = -1;
    for (std::size_t i = 0; i < result.intervals.size(); ++i) {
      RepairInterval& iv = result.intervals[i];
      if (pass > 0 && !refilled(iv)) {
        iv = previous_intervals[i];
        for (int f = iv.first; f <= iv.last; ++f) result.repaired.set(f, iv.marker, previous.position(f, iv.marker));
        continue;
      }
      const int k = layout_of_column[iv.marker];
      if (k != current) {
        load_column(k, rebuilt_column, bad_column, rotation_column);
        // X̂ corrected where the fills read it: this marker's intervals (they come together) and the frames
        // their borders, border velocities and border search may reach. First its pose-dependent offset,
        // then the own-body alignment.
        const PoseOffsetModel& model = pose_models[static_cast<std::size_t>(k)];
        const bool align = options.fill.blend != BlendKind::kNone && options.fill.body_fit_min_markers > 0;
        std::vector<int> companions;  // the other layout markers on its main joint
        if (align)
          for (int q = 0; q < m; ++q)
            if (q != k && main_joint[q] == main_joint[k] && match.take_column[q] >= 0) companions.push_back(q);
        const int margin = options.fill.search_window + 3;
        int next = 0;  // the first frame not corrected yet (the intervals come in order)
        for (std::size_t e = i; e < result.intervals.size() && result.intervals[e].marker == iv.marker; ++e) {
          const int from = std::max(next, result.intervals[e].first - margin);
          const int to = std::min(n - 1, result.intervals[e].last + margin);
          if (!model.empty())
            for (int f = from; f <= to; ++f) {
              const RigidTransform* pose = robust.frame(f);
              rebuilt_column[f] += subject.lab.rotation * pose[main_joint[k]].rotation * model.local_offset(skeleton, pose);
            }
          if (align)
            align_to_own_body(*x, match.take_column, companions, rebuilt, bad, from, to, options.fill, rebuilt_column,
                              rotation_column);
          next = std::max(next, to + 1);
        }
        current = k;
      }
      fill_interval(*x, rebuilt_column, iv.marker, bad_column, iv, options.fill, take.rate, result.repaired,
                    options.fill.blend_in_joint_frame ? &rotation_column : nullptr);
      iv.fill = blend_name(options.fill.blend);
      if (options.fill.donor_check_m > 0 && options.fill.blend != BlendKind::kNone)
        check_fill_against_donors(unmarked, layout_columns, iv, options.fill, result.repaired, &joint_of_column);
      if (options.fill.limb_check_factor > 0 && options.fill.blend != BlendKind::kNone && iv.reason == IntervalReason::kMissing &&
          iv.fill == blend_name(options.fill.blend))
        check_unobserved_limb(subject, robust, unmarked, match.take_column, k, iv, options.fill, root_markers,
                              std::max(1, options.robust.prior_trunk_min_markers), result.repaired);
    }
  }
  // Relabelled samples that no fill overwrote: intervals of their own (runs per marker).
  if (!relabelled.empty()) {
    for (int k = 0; k < m; ++k) {
      const int c = match.take_column[k];
      if (c < 0) continue;
      for (int f = 0; f < n;) {
        if (!relabelled[static_cast<std::size_t>(f) * m + k] || bad[static_cast<std::size_t>(f) * m + k]) {
          ++f;
          continue;
        }
        int e = f;
        while (e + 1 < n && relabelled[static_cast<std::size_t>(e + 1) * m + k] && !bad[static_cast<std::size_t>(e + 1) * m + k]) ++e;
        RepairInterval iv;
        iv.marker = c;
        iv.first = f;
        iv.last = e;
        iv.reason = IntervalReason::kRelabelled;
        iv.fill = "relabelled";
        for (int g = f; g <= e; ++g) iv.frames_missing += !take.valid(g, c);
        result.intervals.push_back(iv);
        f = e + 1;
      }
    }
    std::sort(result.intervals.begin(), result.intervals.end(), [](const RepairInterval& a, const RepairInterval& b) {
      return a.marker != b.marker ? a.marker < b.marker : a.first < b.first;
    });
  }
  if (options.gaps_only)  // what was seen stays bit for bit (the fills only wrote missing samples)
    for (int f = 0; f < n; ++f)
      for (int c = 0; c < take.num_markers(); ++c)
        if (take.valid(f, c)) result.repaired.set(f, c, take.position(f, c));
  // Markers kept out of the repair: as they were, bit for bit (a relabelled swap may have moved a
  // sample into one; the relabelled intervals of such markers go too).
  for (int c = 0; c < take.num_markers(); ++c) {
    if (may_change[static_cast<std::size_t>(c)]) continue;
    ++result.kept_markers;
    for (int f = 0; f < n; ++f) {
      result.repaired.position(f, c) = take.position(f, c);
      result.repaired.set_valid(f, c, take.valid(f, c));
    }
  }
  if (result.kept_markers > 0)
    result.intervals.erase(std::remove_if(result.intervals.begin(), result.intervals.end(),
                                          [&](const RepairInterval& iv) { return !may_change[static_cast<std::size_t>(iv.marker)]; }),
                           result.intervals.end());
  result.changed.assign(static_cast<std::size_t>(n) * take.num_markers(), 0);
  for (const auto& iv : result.intervals)
    for (int f = iv.first; f <= iv.last; ++f) result.changed[static_cast<std::size_t>(f) * take.num_markers() + iv.marker] = 1;
  result.seconds.fill = since(t0) - result.seconds.refill_solve;

  // Ȳ.
  if (options.final_solve) {
    t0 = Clock::now();
    // From the robust solve's pose of each frame when the reference has channels: the repaired markers
    // are close to it, so no cold starts (and no wrong minima) and few iterations.
    plain.progress = progress.next(n);
    result.final = solve_take(subject, result.repaired, plain, has_channels ? &robust_channels : nullptr);
    result.seconds.final_solve = since(t0);
  }
  progress.finish();
  result.seconds.total = since(t_start);
  return result;
}

nlohmann::json repair_report_json(const RepairResult& result, const MarkerTake& input, const RepairOptions& options,
                                  const std::string& input_path, const std::string& output_path) {
  nlohmann::json j;
  j["format"] = "kinrepair-repair-report";
  j["version"] = 1;
  j["input"] = input_path;
  j["output"] = output_path;
  j["frames"] = input.num_frames();
  j["markers"] = input.num_markers();
  j["rate"] = input.rate;
  j["first_frame"] = input.first_frame;
  nlohmann::json intervals = nlohmann::json::array();
  std::size_t filled = 0, missing_filled = 0;
  for (const auto& iv : result.intervals) {
    intervals.push_back({{"marker", input.labels[iv.marker]},
                         {"first", iv.first},
                         {"last", iv.last},
                         {"reason", interval_reason_name(iv.reason)},
                         {"fill", iv.fill},
                         {"frames_missing", iv.frames_missing}});
    filled += static_cast<std::size_t>(iv.last - iv.first + 1);
    missing_filled += static_cast<std::size_t>(iv.frames_missing);
  }
  j["intervals"] = std::move(intervals);
  // Gaps longer than --max-gap: left missing for a person (marker, frames, how many missing).
  nlohmann::json left = nlohmann::json::array();
  for (const auto& iv : result.left_gaps)
    left.push_back({{"marker", input.labels[iv.marker]}, {"first", iv.first}, {"last", iv.last},
                    {"frames_missing", iv.frames_missing}});
  j["gaps_left"] = std::move(left);
  nlohmann::json per_reason = {{"missing", 0}, {"far-from-reference", 0}, {"joint-disagreement", 0}, {"relabelled", 0}};
  for (const auto& iv : result.intervals) per_reason[interval_reason_name(iv.reason)] = per_reason[interval_reason_name(iv.reason)].get<int>() + 1;
  std::size_t missing_left = 0;
  for (int f = 0; f < result.repaired.num_frames(); ++f)
    for (int c = 0; c < result.repaired.num_markers(); ++c) missing_left += !result.repaired.valid(f, c);
  nlohmann::json s;
  s["intervals"] = result.intervals.size();
  s["intervals_by_reason"] = per_reason;
  s["filled_samples"] = filled;
  s["filled_missing_samples"] = missing_filled;
  s["missing_samples_left"] = missing_left;
  s["untouched_markers"] = result.untouched_markers;
  s["missing_layout_markers"] = result.missing_layout_markers;
  s["input_solve_rms_mm"] = result.input_solve.marker_rms * 1000.0;
  if (result.final) s["output_solve_rms_mm"] = result.final->summary.marker_rms * 1000.0;
  s["seconds"] = {{"ordinary_solve", result.seconds.ordinary_solve}, {"reference", result.seconds.reference},
                  {"rebuild", result.seconds.rebuild},               {"detect", result.seconds.detect},
                  {"fill", result.seconds.fill},                     {"refill_solve", result.seconds.refill_solve},
                  {"final_solve", result.seconds.final_solve},       {"total", result.seconds.total}};
  s["refill_passes"] = result.refill_passes;
  // Invented data (invented.h): filled samples with no observation near them, per marker.
  const InventedSummary invented = find_invented(input, result.changed);
  s["invented_samples"] = invented.samples;
  s["invented_max_fraction"] = invented.max_fraction;
  nlohmann::json inv = nlohmann::json::array();
  for (const InventedMarker& im : invented.markers)
    inv.push_back({{"marker", input.labels[im.column]}, {"frames", im.frames}, {"fraction", im.fraction}});
  s["invented_markers"] = std::move(inv);
  s["frames_per_second"] = result.seconds.total > 0 ? input.num_frames() / result.seconds.total : 0.0;
  j["summary"] = std::move(s);
  const auto& d = options.detect;
  const auto& f = options.fill;
  j["settings"] = {{"joint_position_threshold_m", d.joint_position_threshold_m},
                   {"joint_rotation_threshold_deg", d.joint_rotation_threshold_deg},
                   {"marker_distance_threshold_m", d.marker_distance_threshold_m},
                   {"marker_distance_factor", d.marker_distance_factor},
                   {"relabel_swaps", d.relabel_swaps},
                   {"path_swap_min_jump_m", d.path_swap.min_jump_m},
                   {"path_swap_max_cross_ratio", d.path_swap.max_cross_ratio},
                   {"path_swap_max_s", d.path_swap.max_span_s},
                   {"path_swap_min_far_fraction", d.path_swap_min_far_fraction},
                   {"blend", blend_name(f.blend)},
                   {"padding_frames", f.padding_frames},
                   {"merge_gap_frames", f.merge_gap_frames},
                   {"search_window", f.search_window},
                   {"max_velocity_offset_m_per_s", f.max_velocity_offset_m_per_s},
                   {"interpolate_frames", f.interpolate_frames},
                   {"donor_check_m", f.donor_check_m},
                   {"donor_rigidity_m", f.donor_rigidity_m},
                   {"donor_window_frames", f.donor_window_frames},
                   {"donor_check_max_s", f.donor_check_max_s},
                   {"donor_check_max_deviation_m", f.donor_check_max_deviation_m},
                   {"donor_check_max_spread_m", f.donor_check_max_spread_m},
                   {"donor_check_min_validation_frames", f.donor_check_min_validation_frames},
                   {"donor_check_short_span_max_distance_m", f.donor_check_short_span_max_distance_m},
                   {"blend_in_joint_frame", f.blend_in_joint_frame},
                   {"limb_check_factor", f.limb_check_factor},
                   {"limb_check_search", f.limb_check_search},
                   {"limb_check_hidden_root_factor", f.limb_check_hidden_root_factor},
                   {"limb_check_any_view_max_s", f.limb_check_any_view_max_s},
                   {"limb_check_pca_factor", f.limb_check_pca_factor},
                   {"pose_offset_ridge", f.pose_offset_ridge},
                   {"pose_offset_reach", f.pose_offset_reach},
                   {"body_fit_min_markers", f.body_fit_min_markers},
                   {"body_fit_max_residual_m", f.body_fit_max_residual_m},
                   {"refine_passes", options.refine_passes},
                   {"gaps_only", options.gaps_only},
                   {"only_markers", options.only_markers},
                   {"exclude_markers", options.exclude_markers},
                   {"max_gap_frames", options.max_gap_frames},
                   {"max_gap_s", options.max_gap_s},
                   {"refill_passes", options.refill_passes},
                   {"refill_min_frames", options.refill_min_frames},
                   {"refill_tolerance", options.refill_tolerance},
                   {"reference", result.reference_name}};
  // The robust solve's settings, when it was the reference.
  if (result.reference_name == "robust-solve") {
    const RobustSolveOptions& r = options.robust;
    j["settings"]["robust"] = {{"outlier_margin_fraction", r.outliers.margin_fraction},
                               {"outlier_margin_m", r.outliers.margin_m},
                               {"jump_m", r.outliers.jump_m},
                               {"jump_max_s", r.outliers.jump_max_s},
                               {"loss_scale_m", r.solve.loss_scale},
                               {"smoothness_weight", r.solve.smoothness_weight},
                               {"prior_weight", r.prior_weight},
                               {"prior_max_markers", r.prior_max_markers},
                               {"prior_trunk_min_markers", r.prior_trunk_min_markers},
                               {"hidden_fill_max_s", r.hidden_fill_max_s},
                               {"hidden_fill_min_own_markers", r.hidden_fill_min_own_markers},
                               {"hidden_fill_max_error_m", r.hidden_fill_max_error_m},
                               {"hidden_fill_pca", r.hidden_fill_pca},
                               {"hidden_fill_pca_window_lengths", r.hidden_fill_pca_window_lengths},
                               {"hidden_fill_pca_window_frames", r.hidden_fill_pca_window_frames},
                               {"hidden_fill_spline_good_m", r.hidden_fill_spline_good_m},
                               {"interpolate_unobserved", r.interpolate_unobserved},
                               {"smoothing_window", r.smoothing_window}};
  }
  return j;
}

}  // namespace kinrepair
