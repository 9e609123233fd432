#include "kinrepair/subject/skinning.h"

#include <numbers>

#include <gtest/gtest.h>

#include "kinrepair/core/error.h"
#include "kinrepair/skeleton/forward_kinematics.h"

namespace kinrepair {
namespace {

// Root (translation + rz) with an upper bone of length 2 along x, rotating about z at its joint.
Subject two_bones() {
  std::vector<Joint> joints(2);
  joints[0].name = "root";
  joints[0].channels = {Dof::kTx, Dof::kTy, Dof::kTz, Dof::kRz};
  joints[1].name = "arm";
  joints[1].parent = 0;
  joints[1].offset = {2.0, 0.0, 0.0};
  joints[1].channels = {Dof::kRz};
  Subject s;
  s.skeleton = Skeleton(joints, 0.01);
  s.layout.markers = {{"A", {{1, 1.0, {1.0, 0.0, 0.0}}}},
                      {"B", {{0, 0.5, {0.0, 1.0, 0.0}}, {1, 0.5, {0.0, 1.0, 0.0}}}}};
  s.lab.scale = 0.01;  // centimetres
  s.lab.rotation = y_up_to_z_up();
  s.lab.translation = {0.0, 0.0, 1.0};
  s.validate();
  return s;
}

TEST(Skin, MatchesHandComputedPositions) {
  const Subject s = two_bones();
  // Root at (1, 0, 0) turned 90 deg about z; arm turned another 90 deg.
  const double pi = std::numbers::pi;
  const double q[] = {1.0, 0.0, 0.0, pi / 2, pi / 2};
  RigidTransform g[2];
  forward_kinematics(s.skeleton, q, g);
  Eigen::Vector3d x[2];
  skin_markers_skeleton(s, g, x);
  // Arm joint: root + Rz(90) (2, 0, 0) = (1, 2, 0); A: arm joint + Rz(180) (1, 0, 0) = (0, 2, 0).
  EXPECT_TRUE(x[0].isApprox(Eigen::Vector3d(0.0, 2.0, 0.0), 1e-12)) << x[0].transpose();
  // B: 0.5 * (root + Rz(90)(0, 1, 0)) + 0.5 * (arm joint + Rz(180)(0, 1, 0)) = 0.5 (0, 0, 0) + 0.5 (1, 1, 0).
  EXPECT_TRUE(x[1].isApprox(Eigen::Vector3d(0.5, 0.5, 0.0), 1e-12)) << x[1].transpose();
  // Lab: (x, y, z) -> 0.01 (x, -z, y) + (0, 0, 1).
  Eigen::Vector3d lab[2];
  skin_markers(s, g, lab);
  EXPECT_TRUE(lab[0].isApprox(Eigen::Vector3d(0.0, 0.0, 1.02), 1e-12)) << lab[0].transpose();
  EXPECT_TRUE(lab[1].isApprox(Eigen::Vector3d(0.005, 0.0, 1.005), 1e-12)) << lab[1].transpose();
}

TEST(Skin, MotionBecomesAFullyValidTake) {
  const Subject s = two_bones();
  Motion motion(3, 5, 0.01);
  for (int f = 0; f < 3; ++f) motion.at(f, 0) = f;  // root slides along x
  const MarkerTake take = skin_markers(s, motion);
  ASSERT_EQ(take.num_frames(), 3);
  ASSERT_EQ(take.num_markers(), 2);
  EXPECT_EQ(take.labels, (std::vector<std::string>{"A", "B"}));
  EXPECT_DOUBLE_EQ(take.rate, 100.0);
  for (int f = 0; f < 3; ++f) {
    EXPECT_TRUE(take.valid(f, 0));
    EXPECT_TRUE(take.valid(f, 1));
    // Rest pose: A at (3 + f, 0, 0) units.
    EXPECT_TRUE(take.position(f, 0).isApprox(Eigen::Vector3d(0.01 * (3 + f), 0.0, 1.0), 1e-12));
  }
  Motion wrong(2, 4, 0.01);
  EXPECT_THROW(skin_markers(s, wrong), Error);
}

}  // namespace
}  // namespace kinrepair
