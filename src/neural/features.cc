// Torso frame (Kabsch), nearest rotation and the 12-float transform blocks (neural/features.h).
#include "kinrepair/neural/features.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>

namespace kinrepair {

bool fit_rigid_frame(const Eigen::Vector3d* layout, const Eigen::Vector3d* observed, const std::uint8_t* valid,
                     int count, RigidTransform& frame) {
  int n = 0;
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  for (int k = 0; k < count; ++k) {
    if (!valid[k]) continue;
    ca += layout[k];
    cb += observed[k];
    ++n;
  }
  if (n < 3) return false;
  ca /= n;
  cb /= n;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  double spread = 0.0;
  for (int k = 0; k < count; ++k) {
    if (!valid[k]) continue;
    const Eigen::Vector3d a = layout[k] - ca;
    h += (observed[k] - cb) * a.transpose();
    spread += a.squaredNorm();
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d s = svd.singularValues();
  // Collinear (or coincident) points leave the rotation about their line undetermined.
  if (!(spread > 1e-12) || !(s(1) > 1e-6 * s(0)) || !(s(0) > 0.0)) return false;
  Eigen::Matrix3d u = svd.matrixU();
  const Eigen::Matrix3d v = svd.matrixV();
  if ((u * v.transpose()).determinant() < 0.0) u.col(2) = -u.col(2);
  frame.rotation = u * v.transpose();
  frame.translation = cb - frame.rotation * ca;
  return true;
}

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d u = svd.matrixU();
  const Eigen::Matrix3d v = svd.matrixV();
  if ((u * v.transpose()).determinant() < 0.0) u.col(2) = -u.col(2);
  return u * v.transpose();
}

void transform_to_floats(const RigidTransform& t, float* out12) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out12[3 * r + c] = static_cast<float>(t.rotation(r, c));
  for (int i = 0; i < 3; ++i) out12[9 + i] = static_cast<float>(t.translation(i));
}

RigidTransform floats_to_transform(const float* in12) {
  RigidTransform t;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) t.rotation(r, c) = in12[3 * r + c];
  for (int i = 0; i < 3; ++i) t.translation(i) = in12[9 + i];
  return t;
}

}  // namespace kinrepair
