// Rigid transforms (rotation + translation) used by forward kinematics.
#pragma once

#include <Eigen/Core>

namespace kinrepair {

// x -> rotation * x + translation. The rotation is kept orthonormal by the code that builds it;
// nothing here re-orthonormalises. Units of translation are whatever the caller uses (skeleton
// units in FK).
struct RigidTransform {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  static RigidTransform identity() { return {}; }

  // Maps a point.
  Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return rotation * p + translation; }
  // Maps a direction (no translation).
  Eigen::Vector3d apply_vector(const Eigen::Vector3d& v) const { return rotation * v; }

  // this * other: applies `other` first, then this.
  RigidTransform compose(const RigidTransform& other) const {
    RigidTransform r;
    r.rotation = rotation * other.rotation;
    r.translation = rotation * other.translation + translation;
    return r;
  }

  // The inverse transform (uses rotation^T, so the rotation must be orthonormal).
  RigidTransform inverse() const {
    RigidTransform r;
    r.rotation = rotation.transpose();
    r.translation = -(r.rotation * translation);
    return r;
  }

  // 4x4 homogeneous matrix.
  Eigen::Matrix4d matrix() const {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = rotation;
    m.topRightCorner<3, 1>() = translation;
    return m;
  }
};

inline RigidTransform operator*(const RigidTransform& a, const RigidTransform& b) { return a.compose(b); }

}  // namespace kinrepair
