// The rigid fit of one point set onto another: weighted Umeyama (1991) without scale, i.e. weighted
// Kabsch / orthogonal Procrustes.
//
// Given pairs (p_i, y_i) with weights w_i >= 0, fit_rigid finds the proper rotation R (det +1) and the
// translation t minimising
//     sum_i w_i |R p_i + t - y_i|^2.
// With the weighted centroids p̄ = sum w_i p_i / W, ȳ = sum w_i y_i / W (W = sum w_i) and the
// cross-covariance H = sum_i w_i (y_i - ȳ)(p_i - p̄)^T = U S V^T (Eigen's JacobiSVD, full U and V),
//     R = U D V^T,  D = diag(1, 1, d),  d = -1 when det(U V^T) < 0 (the best orthogonal map would be a
//                                        reflection; the last singular direction is flipped), else 1,
//     t = ȳ - R p̄.
// Pairs of weight 0 are skipped: their points are never read, so they may be anything (NaN included).
// The fit also returns what callers check for degenerate sets: the singular values of H (descending:
// s(1) close to 0 means the points are (nearly) collinear and the rotation about their line is
// undetermined), the weighted spread sum w_i |p_i - p̄|^2 and the number of pairs used. The similarity
// fit (Umeyama with scale) follows from the same values: scale = (s(0) + s(1) + d s(2)) / spread,
// t = ȳ - scale R p̄ (similarity_scale below).
//
// One implementation for the whole library (the automatic subject's segment poses, the calibration's
// lab transform, the rigid donor fill, the neural reference's torso frame): the arithmetic is written
// once, in one order, so the same points give the same bits wherever they are fitted.
#pragma once

#include <Eigen/Core>

namespace kinrepair {

struct RigidFit {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // R
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();   // t
  Eigen::Vector3d from_centroid = Eigen::Vector3d::Zero();  // p̄
  Eigen::Vector3d to_centroid = Eigen::Vector3d::Zero();    // ȳ
  Eigen::Vector3d singular_values = Eigen::Vector3d::Zero();  // of H, descending
  bool reflection = false;  // d = -1: the last singular direction was flipped to keep det(R) = +1
  double spread = 0.0;      // sum w_i |p_i - p̄|^2
  double weight = 0.0;      // W = sum w_i
  int count = 0;            // pairs with w_i > 0; with none the fit is the identity (all else 0)

  Eigen::Vector3d apply(const Eigen::Vector3d& p) const { return rotation * p + translation; }
  // Umeyama's scale of the similarity fit over the same pairs (not finite when spread is 0).
  double similarity_scale() const;
};

// The fit over pairs i = 0 .. count-1 of from[i] -> to[i] with weight(i) (a callable returning the
// weight as double, e.g. [&](int i) { return valid[i] ? 1.0 : 0.0; }).
template <class Weight>
RigidFit fit_rigid(int count, const Eigen::Vector3d* from, const Eigen::Vector3d* to, Weight&& weight);

// The same with every weight 1.
RigidFit fit_rigid(int count, const Eigen::Vector3d* from, const Eigen::Vector3d* to);

// The proper rotation nearest to m in the Frobenius norm: U D V^T of m's SVD as above.
Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& m);

namespace rigid_fit_detail {
// R, t, singular values and reflection from the centroids and H (fit.from_centroid, fit.to_centroid set).
void finish(RigidFit& fit, const Eigen::Matrix3d& h);
}  // namespace rigid_fit_detail

template <class Weight>
RigidFit fit_rigid(int count, const Eigen::Vector3d* from, const Eigen::Vector3d* to, Weight&& weight) {
  RigidFit fit;
  Eigen::Vector3d mp = Eigen::Vector3d::Zero(), my = Eigen::Vector3d::Zero();
  for (int i = 0; i < count; ++i) {
    const double w = weight(i);
    if (!(w > 0.0)) continue;
    fit.weight += w;
    mp += w * from[i];
    my += w * to[i];
    ++fit.count;
  }
  if (fit.count == 0) return fit;
  mp /= fit.weight;
  my /= fit.weight;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (int i = 0; i < count; ++i) {
    const double w = weight(i);
    if (!(w > 0.0)) continue;
    h.noalias() += w * (to[i] - my) * (from[i] - mp).transpose();
    fit.spread += w * (from[i] - mp).squaredNorm();
  }
  fit.from_centroid = mp;
  fit.to_centroid = my;
  rigid_fit_detail::finish(fit, h);
  return fit;
}

}  // namespace kinrepair
