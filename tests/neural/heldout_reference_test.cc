// The held-out reference accuracy harness (eval/reference_accuracy.h, bench/reference_accuracy.cc): scoring
// checked on errors known by construction, the exact subject's offsets, and the ordinary solve of a clean
// held-out clip (exact markers of the exact subject) close to the truth.
#include <cmath>
#include <cstdio>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "kinrepair/calibrate/template.h"
#include "kinrepair/eval/reference_accuracy.h"
#include "kinrepair/io/asf_amc.h"
#include "kinrepair/neural/model.h"
#include "kinrepair/neural/neural_reference.h"
#include "kinrepair/solve/solver.h"
#include "kinrepair/synth/template_motion.h"
#include "eval/reference_accuracy_internal.h"
#include "test_support.h"

namespace kinrepair {
namespace {

TEST(HeldOutReference, ScoringGivesKnownErrors) {
  const Subject subject = load_template("cmu41");
  synth::TemplateMotionOptions mo;
  mo.frames = 30;
  const Motion motion = synth::make_template_motion(subject, mo);
  const JointTrajectory truth = joint_trajectory(subject.skeleton, motion);
  const std::vector<int> joints = rotation_joints(subject.skeleton);
  // Every CMU joint but the two hip joints (no channels; their pose is the root's).
  ASSERT_EQ(static_cast<int>(joints.size()), subject.skeleton.num_joints() - 2);
  for (int j : joints) {
    EXPECT_NE(subject.skeleton.joint(j).name, "lhipjoint");
    EXPECT_NE(subject.skeleton.joint(j).name, "rhipjoint");
  }
  const int nj = static_cast<int>(joints.size());
  int legs = 0, arms = 0, torso = 0;
  for (int j : joints) {
    const BodyPart p = joint_body_part(subject.skeleton.joint(j).name);
    (p == BodyPart::kLegs ? legs : p == BodyPart::kArms ? arms : torso)++;
  }
  EXPECT_EQ(legs, 8);
  EXPECT_EQ(arms, 14);
  EXPECT_EQ(torso, 7);

  // The truth against itself: exactly 0.
  const JointErrors self = score_joints(subject, truth, truth, joints);
  EXPECT_EQ(self.all.count, static_cast<std::int64_t>(mo.frames) * nj);
  EXPECT_EQ(self.all.position_m, 0.0);
  EXPECT_EQ(self.all.rotation_rad, 0.0);

  // One joint (lfemur) moved by 5 cm in the lab (3-4-0 cm, skeleton units = metres / lab scale) and turned
  // by 30 degrees about a fixed axis in every frame: the means are exactly those over the scored joints.
  const int femur = subject.skeleton.find_joint("lfemur");
  ASSERT_GE(femur, 0);
  JointTrajectory moved = truth;
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(M_PI / 6.0, Eigen::Vector3d(1, 2, 2).normalized()).toRotationMatrix();
  for (int f = 0; f < moved.num_frames(); ++f) {
    RigidTransform& g = moved.whole_frame(f)[femur];
    g.translation += Eigen::Vector3d(0.03, 0.04, 0.0) / subject.lab.scale;
    g.rotation = g.rotation * turn;
  }
  const JointErrors e = score_joints(subject, truth, moved, joints);
  EXPECT_NEAR(e.all.mean_position_m(), 0.05 / nj, 1e-12);
  EXPECT_NEAR(e.all.mean_rotation_rad(), (M_PI / 6.0) / nj, 1e-12);
  const JointErrorSums& leg = e.parts[static_cast<int>(BodyPart::kLegs)];
  EXPECT_NEAR(leg.mean_position_m(), 0.05 / legs, 1e-12);
  EXPECT_NEAR(leg.mean_rotation_rad(), (M_PI / 6.0) / legs, 1e-12);
  EXPECT_EQ(e.parts[static_cast<int>(BodyPart::kArms)].position_m, 0.0);
  EXPECT_EQ(e.parts[static_cast<int>(BodyPart::kTorso)].rotation_rad, 0.0);
  // Pooling is sum / count: two copies pool to the same means.
  JointErrors pooled = e;
  pooled.add(e);
  EXPECT_EQ(pooled.all.count, 2 * e.all.count);
  EXPECT_NEAR(pooled.all.mean_position_m(), e.all.mean_position_m(), 1e-15);

  // The angle is accurate near 0 (atan2, not acos) and up to pi.
  const Eigen::Matrix3d r = turn;
  EXPECT_NEAR(rotation_angle(r, r * Eigen::AngleAxisd(1e-7, Eigen::Vector3d::UnitZ()).toRotationMatrix()), 1e-7, 1e-15);
  EXPECT_NEAR(rotation_angle(r, r * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix()), M_PI, 1e-9);
  // A wrong size is an Error.
  JointTrajectory shorter(truth.num_frames() - 1, truth.num_joints());
  for (int f = 0; f < shorter.num_frames(); ++f) truth.get_frame(f, shorter.whole_frame(f));
  EXPECT_THROW(score_joints(subject, truth, shorter, joints), Error);
}

TEST(HeldOutReference, SpreadAndSeeds) {
  std::vector<NeuralMotionFile> files(10);
  for (int i = 0; i < 10; ++i) files[i].amc = std::to_string(i);
  const auto three = spread_files(files, 3);  // floor((2i + 1) * 10 / 6): 1, 5, 8
  ASSERT_EQ(three.size(), 3u);
  EXPECT_EQ(three[0].amc, "1");
  EXPECT_EQ(three[1].amc, "5");
  EXPECT_EQ(three[2].amc, "8");
  EXPECT_EQ(spread_files(files, 20).size(), 10u);
  EXPECT_EQ(name_seed("a"), 0xaf63dc4c8601ec8cULL);  // FNV-1a 64 test vector
}

// The first held-out HDM05 clip of the spread (`reference_accuracy --clips 1`), 120 frames.
HeldOutClip short_clip(TruthLimits limits) {
  const Subject tmpl = load_template("cmu41");
  const auto pool = hdm05_files(neural_data_split(testing::data_dir()).validation);
  EXPECT_EQ(pool.size(), 99u);  // actors mm and tr (docs/neural.md)
  return load_held_out_clip(spread_files(pool, 1).at(0), tmpl, 120, 0.0, limits);
}

TEST(HeldOutReference, SubjectKeepsTheTemplateOffsetsInMetres) {
  KINREPAIR_REQUIRE_DATA();
  const Subject tmpl = load_template("cmu41");
  const AsfSkeleton asf = read_asf(testing::data_file("motions/hdm05/asf/HDM_mm.asf"));
  const Subject s = subject_on_skeleton(tmpl, asf.skeleton, "mm");
  EXPECT_EQ(s.lab.scale, asf.skeleton.metres_per_unit());
  ASSERT_EQ(s.layout.num_markers(), tmpl.layout.num_markers());
  for (int k = 0; k < s.layout.num_markers(); ++k) {
    const LayoutMarker& a = s.layout.markers[k];
    const LayoutMarker& b = tmpl.layout.markers[k];
    EXPECT_EQ(a.label, b.label);
    ASSERT_EQ(a.attachments.size(), b.attachments.size());
    for (std::size_t i = 0; i < a.attachments.size(); ++i) {
      EXPECT_EQ(s.skeleton.joint(a.attachments[i].joint).name, tmpl.skeleton.joint(b.attachments[i].joint).name);
      EXPECT_EQ(a.attachments[i].weight, b.attachments[i].weight);
      EXPECT_LT((a.attachments[i].offset * s.lab.scale - b.attachments[i].offset * tmpl.lab.scale).norm(), 1e-12);
    }
  }
  // Both limit modes give a truth inside the subject's limits (the solver can reach it).
  for (TruthLimits mode : {TruthLimits::kWiden, TruthLimits::kClamp}) {
    const HeldOutClip clip = short_clip(mode);
    const Skeleton& sk = clip.subject.skeleton;
    for (int f = 0; f < clip.motion.num_frames; ++f)
      for (int c = 0; c < sk.num_channels(); ++c) {
        ASSERT_GE(clip.motion.at(f, c), sk.channel_limit(c).lo);
        ASSERT_LE(clip.motion.at(f, c), sk.channel_limit(c).hi);
      }
  }
}

TEST(HeldOutReference, OrdinarySolveOfACleanHeldOutClip) {
  KINREPAIR_REQUIRE_DATA();
  // Exact markers (no noise) of the exact subject, ASF limits kept and the truth clamped into them: the
  // truth is a zero-residual pose of the solve, so every joint the markers determine comes out at the
  // truth up to the solver's tolerances (1e-5 rad steps). Not determined: lthumb and rthumb (no marker on
  // them or below them: they keep their warm start) and lowerneck (no marker of its own; its rotation
  // trades against upperneck's under CLAV and the four head markers). Bounds: 1 mm for every joint's
  // position, 0.5 degrees for every determined joint's rotation (measured: 0.00 mm and 0.0 degrees, see
  // the printout), about 100 times what a converged solve leaves and far below the 5-20 degrees a wrong
  // minimum or a swapped limb gives.
  const HeldOutClip clip = short_clip(TruthLimits::kClamp);
  SolveOptions plain;
  plain.num_threads = 2;
  plain.allow_missing_markers = true;
  const SolveResult solved = solve_take(clip.subject, clip.clean, plain);
  const JointTrajectory ordinary = joint_trajectory(clip.subject.skeleton, solved.motion);
  const std::vector<int> joints = rotation_joints(clip.subject.skeleton);
  std::printf("%s, %d frames: ordinary solve %s\n", clip.name.c_str(), clip.motion.num_frames,
              solved.summary.to_string().c_str());
  EXPECT_LT(solved.summary.marker_rms, 1e-4);
  for (int j : joints) {
    const std::string& name = clip.subject.skeleton.joint(j).name;
    const JointErrorSums e = score_joints(clip.subject, clip.truth, ordinary, {j}).all;
    std::printf("  %-10s %.3f mm %.2f deg\n", name.c_str(), 1000 * e.mean_position_m(), e.mean_rotation_rad() * 180 / M_PI);
    EXPECT_LT(e.mean_position_m(), 0.001) << name;
    if (name != "lthumb" && name != "rthumb" && name != "lowerneck") EXPECT_LT(e.mean_rotation_rad() * 180 / M_PI, 0.5) << name;
  }

  // The neural chain on the same clip as recorded (TruthLimits::kWiden: the clamped poses lie outside what
  // the network was trained on, and it is worse on them) runs and lands near where docs/neural.md's held-out
  // samples put it (3.9 cm): a loose bound of 8 cm on the mean joint position.
  if (!std::filesystem::exists(default_model_path("cmu41"))) GTEST_SKIP() << "no shipped model";
  const HeldOutClip raw = short_clip(TruthLimits::kWiden);
  const NeuralReference neural = NeuralReference::with_default_model("cmu41");
  const MarkerMatch match = match_markers(raw.subject.layout, raw.clean);
  const JointErrors n = score_joints(raw.subject, raw.truth, neural.solve(raw.subject, raw.clean, match, nullptr, {2, {}}).globals, joints);
  std::printf("neural: %.2f cm %.1f deg\n", 100 * n.all.mean_position_m(), n.all.mean_rotation_rad() * 180 / M_PI);
  EXPECT_LT(n.all.mean_position_m(), 0.08);
}

}  // namespace
}  // namespace kinrepair
