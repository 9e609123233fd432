// The rigid fit (core/rigid_fit.h) on point sets whose answer is known by hand.
#include "kinrepair/core/rigid_fit.h"

#include <gtest/gtest.h>

#include <Eigen/LU>

#include <cmath>
#include <limits>
#include <vector>

namespace kinrepair {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

// Points +-3 e_x, +-2 e_y, +-1 e_z: centroid 0, sum p p^T = diag(18, 8, 2), spread 28.
std::vector<Vector3d> axis_points() {
  return {{3, 0, 0}, {-3, 0, 0}, {0, 2, 0}, {0, -2, 0}, {0, 0, 1}, {0, 0, -1}};
}

std::vector<Vector3d> mapped(const std::vector<Vector3d>& p, const Matrix3d& r, const Vector3d& t, double s = 1.0) {
  std::vector<Vector3d> y;
  for (const Vector3d& x : p) y.push_back(s * r * x + t);
  return y;
}

TEST(RigidFit, PureTranslation) {
  const std::vector<Vector3d> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const std::vector<Vector3d> y = mapped(p, Matrix3d::Identity(), {1, 2, 3});
  const RigidFit fit = fit_rigid(4, p.data(), y.data());
  EXPECT_EQ(fit.count, 4);
  EXPECT_EQ(fit.weight, 4.0);
  EXPECT_LT((fit.rotation - Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT((fit.translation - Vector3d(1, 2, 3)).norm(), 1e-12);
  EXPECT_LT((fit.from_centroid - Vector3d(0.25, 0.25, 0.25)).norm(), 1e-15);
  EXPECT_LT((fit.to_centroid - Vector3d(1.25, 2.25, 3.25)).norm(), 1e-15);
  EXPECT_NEAR(fit.spread, 2.25, 1e-15);  // |p - p̄|^2: 3/16 for the origin, 11/16 for each unit point
  EXPECT_FALSE(fit.reflection);
}

TEST(RigidFit, QuarterTurnAboutZ) {
  // R e_x = e_y, R e_y = -e_x.
  Matrix3d r;
  r << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  const std::vector<Vector3d> p = axis_points();
  const std::vector<Vector3d> y = mapped(p, r, {0.5, 0, -1});
  const RigidFit fit = fit_rigid(6, p.data(), y.data());
  EXPECT_LT((fit.rotation - r).norm(), 1e-12);
  EXPECT_LT((fit.translation - Vector3d(0.5, 0, -1)).norm(), 1e-12);
  // H = R diag(18, 8, 2): singular values 18, 8, 2.
  EXPECT_LT((fit.singular_values - Vector3d(18, 8, 2)).norm(), 1e-12);
  EXPECT_DOUBLE_EQ(fit.spread, 28.0);
  EXPECT_NEAR(fit.similarity_scale(), 1.0, 1e-12);
  EXPECT_LT((fit.apply({1, 0, 0}) - Vector3d(0.5, 1, -1)).norm(), 1e-12);
}

TEST(RigidFit, MirrorImageGivesTheBestProperRotation) {
  // y = diag(-1, 1, 1) p: H = diag(-18, 8, 2). The best orthogonal map is the mirror itself; the best
  // rotation flips the direction of the smallest singular value (z): R = diag(-1, 1, -1), a half turn
  // about y, and the similarity scale is (18 + 8 - 2) / 28 = 6/7.
  const std::vector<Vector3d> p = axis_points();
  const std::vector<Vector3d> y = mapped(p, Eigen::Vector3d(-1, 1, 1).asDiagonal(), Vector3d::Zero());
  const RigidFit fit = fit_rigid(6, p.data(), y.data());
  EXPECT_TRUE(fit.reflection);
  EXPECT_LT((fit.rotation - Matrix3d(Eigen::Vector3d(-1, 1, -1).asDiagonal())).norm(), 1e-12);
  EXPECT_NEAR(fit.rotation.determinant(), 1.0, 1e-12);
  EXPECT_NEAR(fit.similarity_scale(), 6.0 / 7.0, 1e-12);
}

TEST(RigidFit, SimilarityScale) {
  const std::vector<Vector3d> p = axis_points();
  const std::vector<Vector3d> y = mapped(p, Matrix3d::Identity(), {1, 1, 1}, 2.0);
  const RigidFit fit = fit_rigid(6, p.data(), y.data());
  EXPECT_NEAR(fit.similarity_scale(), 2.0, 1e-12);  // (36 + 16 + 4) / 28
  EXPECT_LT((fit.rotation - Matrix3d::Identity()).norm(), 1e-12);
}

TEST(RigidFit, WeightsMoveTheCentroidsAndZeroWeightsAreNotRead) {
  // p = (0,0,0), (1,0,0), (0,1,0) with weights 2, 1, 1: p̄ = (1/4, 1/4, 0); spread = 2 (1/8) + 5/8 + 5/8.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Vector3d> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {nan, nan, nan}};
  const std::vector<Vector3d> y = {{0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {nan, 0, 0}};
  const std::vector<double> w = {2, 1, 1, 0};
  const RigidFit fit = fit_rigid(4, p.data(), y.data(), [&](int i) { return w[static_cast<std::size_t>(i)]; });
  EXPECT_EQ(fit.count, 3);
  EXPECT_EQ(fit.weight, 4.0);
  EXPECT_EQ(fit.from_centroid, Vector3d(0.25, 0.25, 0));
  EXPECT_EQ(fit.to_centroid, Vector3d(0.25, 0.25, 1));
  EXPECT_DOUBLE_EQ(fit.spread, 1.5);
  EXPECT_LT((fit.rotation - Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT((fit.translation - Vector3d(0, 0, 1)).norm(), 1e-12);
  // Collinear points: the second singular value is 0.
  const std::vector<Vector3d> line = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  EXPECT_NEAR(fit_rigid(3, line.data(), line.data()).singular_values(1), 0.0, 1e-12);
}

TEST(RigidFit, NoPairsGivesTheIdentity) {
  const std::vector<Vector3d> p = {{1, 2, 3}};
  const RigidFit fit = fit_rigid(1, p.data(), p.data(), [](int) { return 0.0; });
  EXPECT_EQ(fit.count, 0);
  EXPECT_EQ(fit.rotation, Matrix3d::Identity());
  EXPECT_EQ(fit.translation, Vector3d::Zero());
}

TEST(RigidFit, NearestRotation) {
  Matrix3d r;
  r << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  EXPECT_LT((nearest_rotation(3.0 * r) - r).norm(), 1e-12);
  // diag(-3, 2, 1) is a reflection times a stretch: the nearest proper rotation also flips the direction
  // of the smallest singular value (z).
  const Matrix3d q = nearest_rotation(Eigen::Vector3d(-3, 2, 1).asDiagonal());
  EXPECT_LT((q - Matrix3d(Eigen::Vector3d(-1, 1, -1).asDiagonal())).norm(), 1e-12);
}

}  // namespace
}  // namespace kinrepair
