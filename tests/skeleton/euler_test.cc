#include "kinrepair/skeleton/euler.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "kinrepair/core/error.h"

namespace kinrepair {
namespace {

constexpr double kPi = std::numbers::pi;

std::vector<EulerOrder> all_orders() {
  std::vector<EulerOrder> orders;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      for (int c = 0; c < 3; ++c) {
        const EulerOrder o{static_cast<Axis>(a), static_cast<Axis>(b), static_cast<Axis>(c)};
        if (is_valid_euler_order(o)) orders.push_back(o);
      }
  return orders;
}

double max_diff(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) { return (a - b).cwiseAbs().maxCoeff(); }

TEST(SkeletonEuler, TwelveValidOrders) {
  // 6 Tait-Bryan + 6 proper Euler orders.
  EXPECT_EQ(all_orders().size(), 12u);
  EXPECT_FALSE(is_valid_euler_order({Axis::kX, Axis::kX, Axis::kY}));
  EXPECT_THROW(euler_to_matrix({Axis::kZ, Axis::kZ, Axis::kX}, Eigen::Vector3d::Zero()), Error);
  EXPECT_THROW(matrix_to_euler(Eigen::Matrix3d::Identity(), {Axis::kY, Axis::kX, Axis::kX}), Error);
}

TEST(SkeletonEuler, ParseOrder) {
  EXPECT_EQ(*parse_euler_order("zyx"), (EulerOrder{Axis::kZ, Axis::kY, Axis::kX}));
  EXPECT_EQ(*parse_euler_order("XZX"), (EulerOrder{Axis::kX, Axis::kZ, Axis::kX}));
  EXPECT_FALSE(parse_euler_order("XXY"));
  EXPECT_FALSE(parse_euler_order("XY"));
  EXPECT_FALSE(parse_euler_order("XYW"));
  EXPECT_EQ(to_string({Axis::kY, Axis::kX, Axis::kZ}), "YXZ");
}

TEST(SkeletonEuler, ElementaryRotationsAreRightHanded) {
  // Hand-derived: +90 degrees about z maps x to y, about x maps y to z, about y maps z to x.
  const double q = kPi / 2;
  EXPECT_LT((axis_rotation(Axis::kZ, q) * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-15);
  EXPECT_LT((axis_rotation(Axis::kX, q) * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitZ()).norm(), 1e-15);
  EXPECT_LT((axis_rotation(Axis::kY, q) * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitX()).norm(), 1e-15);
}

TEST(SkeletonEuler, ComposeIsLeftToRight) {
  // ZYX (a, b, c) = Rz(a) Ry(b) Rx(c): with a = 90, c = 90 the y axis goes Rx: y -> z, Rz: z -> z.
  const Eigen::Matrix3d r = euler_to_matrix({Axis::kZ, Axis::kY, Axis::kX}, {kPi / 2, 0.0, kPi / 2});
  EXPECT_LT((r * Eigen::Vector3d::UnitY() - Eigen::Vector3d::UnitZ()).norm(), 1e-15);
  // And x: Rx leaves x, Rz maps it to y.
  EXPECT_LT((r * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-15);
}

TEST(SkeletonEuler, RoundTripAllOrdersRandom) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> outer(-kPi + 1e-9, kPi - 1e-9);
  for (const EulerOrder& o : all_orders()) {
    const bool proper = o[0] == o[2];
    std::uniform_real_distribution<double> middle(proper ? 1e-6 : -kPi / 2 + 1e-6,
                                                  proper ? kPi - 1e-6 : kPi / 2 - 1e-6);
    for (int n = 0; n < 2000; ++n) {
      const Eigen::Vector3d angles(outer(rng), middle(rng), outer(rng));
      const Eigen::Matrix3d r = euler_to_matrix(o, angles);
      const Eigen::Vector3d back = matrix_to_euler(r, o);
      // Inside the principal range the angles themselves come back.
      ASSERT_LT((back - angles).cwiseAbs().maxCoeff(), 1e-7) << to_string(o) << " " << angles.transpose();
      ASSERT_LT(max_diff(euler_to_matrix(o, back), r), 1e-14) << to_string(o);
    }
  }
}

TEST(SkeletonEuler, GimbalLockComposesBack) {
  // Middle angle at and next to the singular values: the angles are not unique, the matrix is.
  const double eps[] = {0.0, 1e-15, 1e-12, 1e-9, 1e-6, -1e-12, -1e-6};
  for (const EulerOrder& o : all_orders()) {
    const bool proper = o[0] == o[2];
    const double singular[] = {proper ? 0.0 : kPi / 2, proper ? kPi : -kPi / 2};
    for (double s : singular)
      for (double e : eps)
        for (double a : {0.3, -2.9, 1.7})
          for (double c : {-0.4, 2.2, 0.0}) {
            const Eigen::Matrix3d r = euler_to_matrix(o, {a, s + e, c});
            const Eigen::Vector3d back = matrix_to_euler(r, o);
            ASSERT_TRUE(back.allFinite());
            ASSERT_LT(max_diff(euler_to_matrix(o, back), r), 1e-13)
                << to_string(o) << " middle " << s + e << " a " << a << " c " << c;
            const Eigen::Vector3d hint(a + 0.01, s, c);
            const Eigen::Vector3d near = matrix_to_euler(r, o, &hint);
            ASSERT_LT(max_diff(euler_to_matrix(o, near), r), 1e-13) << to_string(o);
          }
  }
}

TEST(SkeletonEuler, HintKeepsCurvesContinuous) {
  // A rotation about z sweeping through +-180 degrees: with the previous angles as hint, the
  // decomposed first angle keeps increasing instead of jumping by 360.
  const EulerOrder zyx{Axis::kZ, Axis::kY, Axis::kX};
  Eigen::Vector3d prev = matrix_to_euler(euler_to_matrix(zyx, {3.0, 0.2, 0.1}), zyx);
  for (double a = 3.0; a < 4.0; a += 0.01) {
    const Eigen::Matrix3d r = euler_to_matrix(zyx, {a, 0.2, 0.1});
    const Eigen::Vector3d e = matrix_to_euler(r, zyx, &prev);
    ASSERT_NEAR(e[0], a, 1e-9);
    ASSERT_NEAR(e[1], 0.2, 1e-9);
    ASSERT_NEAR(e[2], 0.1, 1e-9);
    prev = e;
  }
  // The hint also picks the second solution (a + pi, pi - b, c + pi) when that one is closer.
  const Eigen::Vector3d other(0.5 + kPi, kPi - 0.3, 0.2 + kPi);
  const Eigen::Matrix3d r = euler_to_matrix(zyx, other);
  const Eigen::Vector3d e = matrix_to_euler(r, zyx, &other);
  EXPECT_LT((e - other).cwiseAbs().maxCoeff(), 1e-9);
}

}  // namespace
}  // namespace kinrepair
