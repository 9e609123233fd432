// Corrections of the rebuilt markers X̂ before the blend: pose-dependent marker offsets (a ridge
// regression on the nearby joints' rotations) and the own-body alignment (a rigid fit to the markers
// of the same body part in view). IntervalFillOptions::pose_offset_ridge, body_fit_min_markers.
#include <algorithm>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include "repair/fill_steps.h"

namespace kinrepair {
namespace {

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

}  // namespace

std::vector<int> pose_read_joints(const Skeleton& skeleton, const std::vector<int>& joints, int main_joint) {
  std::vector<int> out;
  auto add = [&out](int j) {
    if (j >= 0 && std::find(out.begin(), out.end(), j) == out.end()) out.push_back(j);
  };
  add(main_joint);
  for (int j : joints) {
    add(j);
    add(skeleton.joint(j).parent);
  }
  return out;
}

void read_pose(const JointTrajectory& reference, int f, const std::vector<int>& joints, RigidTransform* pose) {
  for (int j : joints) pose[j] = reference.at(f, j);
}

void align_to_own_body(const MarkerTake& take, const std::vector<int>& take_column, const std::vector<int>& companions,
                       const RebuiltMarkers& rebuilt, const FrameGrid<std::uint8_t>& bad, int first,
                       int last, const IntervalFillOptions& o, std::vector<Eigen::Vector3d>& rebuilt_column,
                       std::vector<Eigen::Matrix3d>& rotation_column) {
  const auto most = static_cast<Eigen::Index>(companions.size());
  if (o.body_fit_min_markers <= 0 || most < o.body_fit_min_markers) return;
  Eigen::Matrix3Xd from(3, most), to(3, most);
  for (int f = first; f <= last; ++f) {
    Eigen::Index count = 0;
    for (int q : companions) {
      if (bad(f, q) || !take.valid(f, take_column[q])) continue;
      from.col(count) = rebuilt(f, q);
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
  std::vector<RigidTransform> pose(static_cast<std::size_t>(reference.num_joints()));
  const std::vector<int> read = pose_read_joints(skeleton, joints, joint);
  for (int i = 0; i < t; ++i) {
    const int f = train[static_cast<std::size_t>(i)];
    read_pose(reference, f, read, pose.data());
    pose_features(skeleton, joints, pose.data(), a.row(i));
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
  std::vector<RigidTransform> pose(static_cast<std::size_t>(reference.num_joints()));
  const std::vector<int> read = pose_read_joints(skeleton, model.joints, joint);
  for (int f = 0; f < input.num_frames(); ++f) {
    read_pose(reference, f, read, pose.data());
    rebuilt[f] += joint_rotation[f] * model.local_offset(skeleton, pose.data());
  }
  return true;
}

}  // namespace kinrepair
