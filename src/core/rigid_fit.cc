// The rigid fit (core/rigid_fit.h): the SVD step shared by every caller.
#include "kinrepair/core/rigid_fit.h"

#include <Eigen/LU>
#include <Eigen/SVD>

namespace kinrepair {

namespace rigid_fit_detail {

void finish(RigidFit& fit, const Eigen::Matrix3d& h) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  fit.reflection = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0;
  if (fit.reflection) d(2, 2) = -1.0;
  // Evaluated into a new matrix, then copied: assigned straight into an existing matrix, Eigen evaluates
  // the triple product in another order, which differs in the last bit (the automatic subject's and the
  // torso frame's fits computed it this way and keep their bits; the calibration's lab transform
  // assigned it and now differs from before by at most an ulp per coefficient).
  const Eigen::Matrix3d rotation = svd.matrixU() * d * svd.matrixV().transpose();
  fit.rotation = rotation;
  fit.singular_values = svd.singularValues();
  const Eigen::Vector3d translation = fit.to_centroid - rotation * fit.from_centroid;
  fit.translation = translation;
}

}  // namespace rigid_fit_detail

double RigidFit::similarity_scale() const {
  const double d = reflection ? -1.0 : 1.0;
  return (singular_values(0) + singular_values(1) + d * singular_values(2)) / spread;
}

RigidFit fit_rigid(int count, const Eigen::Vector3d* from, const Eigen::Vector3d* to) {
  return fit_rigid(count, from, to, [](int) { return 1.0; });
}

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0) d(2, 2) = -1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

}  // namespace kinrepair
