#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "kinrepair/core/error.h"
#include "kinrepair/skeleton/euler.h"
#include "kinrepair/skeleton/forward_kinematics.h"

namespace kinrepair {
namespace {

constexpr double kPi = std::numbers::pi;

// Root at the origin with Tx Ty Tz Rz, child 1 unit along x with Rz, end site 1 unit along x.
Skeleton two_joint_chain() {
  Joint root;
  root.name = "root";
  root.channels = {Dof::kTx, Dof::kTy, Dof::kTz, Dof::kRz};
  Joint child;
  child.name = "child";
  child.parent = 0;
  child.offset = {1, 0, 0};
  child.channels = {Dof::kRz};
  child.end_site = Eigen::Vector3d(1, 0, 0);
  return Skeleton({root, child}, 0.01);
}

TEST(SkeletonModel, ChannelsAndLookups) {
  const Skeleton s = two_joint_chain();
  EXPECT_EQ(s.num_joints(), 2);
  EXPECT_EQ(s.num_channels(), 5);
  EXPECT_EQ(s.joint(1).first_channel, 4);
  EXPECT_EQ(s.find_joint("child"), 1);
  EXPECT_EQ(s.find_joint("nope"), -1);
  EXPECT_EQ(s.channel_joint(4), 1);
  EXPECT_EQ(s.channel_dof(3), Dof::kRz);
  EXPECT_FALSE(s.channel_limit(0).is_limited());
  EXPECT_EQ(s.children(0), std::vector<int>{1});
  EXPECT_EQ(s.num_end_sites(), 1);
  EXPECT_DOUBLE_EQ(s.metres_per_unit(), 0.01);
  EXPECT_DOUBLE_EQ(s.with_metres_per_unit(0.0254).metres_per_unit(), 0.0254);
}

TEST(SkeletonModel, RejectsBrokenHierarchies) {
  Joint root;
  root.name = "root";
  Joint a;
  a.name = "a";
  a.parent = 1;  // itself
  EXPECT_THROW(Skeleton({root, a}), Error);
  a.parent = -1;  // second root
  EXPECT_THROW(Skeleton({root, a}), Error);
  a.parent = 0;
  a.channels = {Dof::kRx};
  a.limits = {{0, 1}, {0, 1}};  // two limits for one channel
  EXPECT_THROW(Skeleton({root, a}), Error);
  a.limits = {{1, 0}};  // lo > hi
  EXPECT_THROW(Skeleton({root, a}), Error);
  a.limits = {};
  a.offset = {std::nan(""), 0, 0};
  EXPECT_THROW(Skeleton({root, a}), Error);
  EXPECT_THROW(Skeleton({root}, -1.0), Error);
}

TEST(FkHandComputed, TwoJointChain) {
  const Skeleton s = two_joint_chain();
  // Root at (1, 2, 3) turned 90 degrees about z; child turned another 90.
  const double frame[] = {1, 2, 3, kPi / 2, kPi / 2};
  RigidTransform g[2];
  forward_kinematics(s, frame, g);
  // Child: root + Rz(90) (1, 0, 0) = (1, 2, 3) + (0, 1, 0).
  EXPECT_LT((g[0].translation - Eigen::Vector3d(1, 2, 3)).norm(), 1e-15);
  EXPECT_LT((g[1].translation - Eigen::Vector3d(1, 3, 3)).norm(), 1e-15);
  // End site: child + Rz(180) (1, 0, 0) = (0, 3, 3).
  Eigen::Vector3d tip;
  end_site_positions(s, g, &tip);
  EXPECT_LT((tip - Eigen::Vector3d(0, 3, 3)).norm(), 1e-15);
  // The child's global frame is Rz(180).
  EXPECT_LT((g[1].rotation - axis_rotation(Axis::kZ, kPi)).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(FkHandComputed, PreAndPostRotation) {
  // pre = Rx(90), post = Rx(-90): a z channel turns about Rx(90) z = -y. Turning (1, 0, 0) by
  // 90 degrees about -y gives (0, 0, 1).
  Joint root;
  root.name = "root";
  root.pre_rotation = axis_rotation(Axis::kX, kPi / 2);
  root.post_rotation = axis_rotation(Axis::kX, -kPi / 2);
  root.channels = {Dof::kRz};
  Joint child;
  child.name = "c";
  child.parent = 0;
  child.offset = {1, 0, 0};
  const Skeleton s({root, child});
  const double frame[] = {kPi / 2};
  RigidTransform g[2];
  forward_kinematics(s, frame, g);
  EXPECT_LT((g[1].translation - Eigen::Vector3d(0, 0, 1)).norm(), 1e-15);
  // Rest pose: pre * post = identity, the child lies on its offset.
  const double rest[] = {0.0};
  forward_kinematics(s, rest, g);
  EXPECT_LT((g[1].translation - Eigen::Vector3d(1, 0, 0)).norm(), 1e-15);
}

TEST(FkHandComputed, TranslationsAreInParentFrameWhereverListed) {
  // [Rz, Tx] and [Tx, Rz] mean the same: translation along the parent's x, then the rotation.
  Joint a;
  a.name = "a";
  a.channels = {Dof::kRz, Dof::kTx};
  Joint b = a;
  b.channels = {Dof::kTx, Dof::kRz};
  Joint c;
  c.name = "c";
  c.parent = 0;
  c.offset = {0, 1, 0};
  const Skeleton sa({a, c}), sb({b, c});
  const double fa[] = {kPi / 2, 2.0}, fb[] = {2.0, kPi / 2};
  RigidTransform ga[2], gb[2];
  forward_kinematics(sa, fa, ga);
  forward_kinematics(sb, fb, gb);
  // (2, 0, 0) + Rz(90) (0, 1, 0) = (1, 0, 0).
  EXPECT_LT((ga[1].translation - Eigen::Vector3d(1, 0, 0)).norm(), 1e-15);
  EXPECT_LT((gb[1].translation - Eigen::Vector3d(1, 0, 0)).norm(), 1e-15);
}

TEST(FkHandComputed, ChannelOrderIsCompositionOrder) {
  // Channels Z then X: R = Rz(90) Rx(90); the child offset (0, 1, 0) -> Rx: (0, 0, 1) -> Rz: (0, 0, 1).
  // With X then Z: Rx(90) Rz(90) (0, 1, 0) = Rx (-1, 0, 0) = (-1, 0, 0).
  Joint zx;
  zx.name = "r";
  zx.channels = {Dof::kRz, Dof::kRx};
  Joint xz = zx;
  xz.channels = {Dof::kRx, Dof::kRz};
  Joint c;
  c.name = "c";
  c.parent = 0;
  c.offset = {0, 1, 0};
  const double f[] = {kPi / 2, kPi / 2};
  RigidTransform g[2];
  forward_kinematics(Skeleton({zx, c}), f, g);
  EXPECT_LT((g[1].translation - Eigen::Vector3d(0, 0, 1)).norm(), 1e-15);
  forward_kinematics(Skeleton({xz, c}), f, g);
  EXPECT_LT((g[1].translation - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-15);
}

TEST(FkBatch, MatchesSingleFrameAndChecksSizes) {
  const Skeleton s = two_joint_chain();
  Motion m(10, s.num_channels(), 0.01);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-3, 3);
  for (double& v : m.values) v = u(rng);
  const auto all = forward_kinematics(s, m);
  const auto pos = joint_positions(s, m);
  ASSERT_EQ(all.size(), 20u);
  ASSERT_EQ(pos.size(), 20u);
  for (int f = 0; f < 10; ++f) {
    RigidTransform g[2];
    forward_kinematics(s, m.frame(f), g);
    for (int j = 0; j < 2; ++j) {
      EXPECT_EQ(all[static_cast<std::size_t>(f * 2 + j)].translation, g[j].translation);
      EXPECT_EQ(pos[static_cast<std::size_t>(f * 2 + j)], g[j].translation);
      // Rotations stay orthonormal.
      EXPECT_LT((g[j].rotation.transpose() * g[j].rotation - Eigen::Matrix3d::Identity()).norm(), 1e-14);
    }
    // Local transforms chain up to the globals.
    const RigidTransform l1 = local_transform(s, 1, m.frame(f));
    EXPECT_LT((g[0].compose(l1).translation - g[1].translation).norm(), 1e-14);
  }
  Motion wrong(10, 4, 0.01);
  EXPECT_THROW(forward_kinematics(s, wrong), Error);
  EXPECT_THROW(joint_positions(s, wrong), Error);
}

TEST(SkeletonTransform, ComposeInverseApply) {
  RigidTransform a;
  a.rotation = euler_to_matrix({Axis::kZ, Axis::kY, Axis::kX}, {0.3, -0.2, 1.1});
  a.translation = {1, -2, 0.5};
  const Eigen::Vector3d p(0.7, 0.1, -3);
  EXPECT_LT((a.inverse().apply(a.apply(p)) - p).norm(), 1e-14);
  EXPECT_LT(((a * a.inverse()).matrix() - Eigen::Matrix4d::Identity()).norm(), 1e-14);
  EXPECT_LT(((a * a).apply(p) - a.apply(a.apply(p))).norm(), 1e-14);
  EXPECT_LT((a.apply_vector(p) - a.rotation * p).norm(), 1e-15);
}

}  // namespace
}  // namespace kinrepair
