// Calibration from markers + an existing solve: synthetic subjects with known ground truth, real takes.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include "kinrepair/calibrate/from_motion.h"
#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/io/asf_amc.h"
#include "kinrepair/skeleton/forward_kinematics.h"
#include "kinrepair/subject/skinning.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

Joint make_joint(const std::string& name, int parent, Vector3d offset, std::vector<Dof> channels) {
  Joint j;
  j.name = name;
  j.parent = parent;
  j.offset = offset;
  j.channels = std::move(channels);
  return j;
}

// A small humanoid: 6-dof root, spine chain, arms and legs; two joints with ASF-style pre/post
// rotations so that the bone frames are not all aligned with the world.
Skeleton make_skeleton() {
  using D = Dof;
  std::vector<Joint> j;
  j.push_back(make_joint("root", -1, {0, 0, 0}, {D::kTx, D::kTy, D::kTz, D::kRz, D::kRy, D::kRx}));
  j.push_back(make_joint("spine", 0, {0, 2, 0}, {D::kRz, D::kRy, D::kRx}));
  j.push_back(make_joint("chest", 1, {0, 8, 0}, {D::kRz, D::kRy, D::kRx}));
  j.push_back(make_joint("head", 2, {0, 7, 0}, {D::kRy, D::kRx}));
  j.push_back(make_joint("larm", 2, {5, 5, 0}, {D::kRz, D::kRy, D::kRx}));
  j.push_back(make_joint("lforearm", 4, {9, 0, 0}, {D::kRx}));
  j.push_back(make_joint("rarm", 2, {-5, 5, 0}, {D::kRz, D::kRy, D::kRx}));
  j.push_back(make_joint("rforearm", 6, {-9, 0, 0}, {D::kRx}));
  j.push_back(make_joint("lthigh", 0, {3, -1, 0}, {D::kRz, D::kRy, D::kRx}));
  j.push_back(make_joint("lshin", 8, {0, -15, 0}, {D::kRx}));
  j.push_back(make_joint("rthigh", 0, {-3, -1, 0}, {D::kRz, D::kRy, D::kRx}));
  j.push_back(make_joint("rshin", 10, {0, -15, 0}, {D::kRx}));
  const Matrix3d c = Eigen::AngleAxisd(0.35, Vector3d(0, 0, 1)).toRotationMatrix();
  for (int k : {9, 11}) {
    j[k].pre_rotation = c;
    j[k].post_rotation = c.transpose();
  }
  return Skeleton(std::move(j), 0.05);
}

// Smooth motion exercising every channel: sums of sines, the root wandering in 3D.
Motion make_motion(const Skeleton& sk, int frames) {
  Motion m(frames, sk.num_channels(), 1.0 / 120.0);
  for (int f = 0; f < frames; ++f) {
    const double t = f / 120.0;
    for (int c = 0; c < sk.num_channels(); ++c) {
      const double ph = 0.7 * c, fr = 0.3 + 0.11 * c;
      if (is_translation(sk.channel_dof(c))) {
        m.at(f, c) = 20.0 * std::sin(fr * t + ph) + 5.0 * std::sin(2.3 * fr * t);
      } else {
        m.at(f, c) = 0.6 * std::sin(2.0 * fr * t + ph) + 0.2 * std::sin(5.1 * fr * t + 2 * ph);
      }
    }
  }
  return m;
}

// Ground truth: 14 rigid markers, 2 blends of joints two moving joints apart (weights identifiable)
// and one parent-child blend (any weight fits it: see from_motion.cc, blend_fit), a lab transform
// whose scale is not metres_per_unit.
Subject make_subject() {
  Subject s;
  s.name = "synthetic";
  s.skeleton = make_skeleton();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-2.5, 2.5);
  const char* singles[] = {"root", "root", "spine", "chest", "chest", "head", "head", "larm",
                           "lforearm", "rarm", "rforearm", "lthigh", "lshin", "rshin"};
  int n = 0;
  for (const char* name : singles) {
    LayoutMarker m;
    m.label = "M" + std::to_string(n++);
    m.attachments.push_back({s.skeleton.find_joint(name), 1.0, Vector3d(u(rng), u(rng), u(rng))});
    s.layout.markers.push_back(m);
  }
  LayoutMarker b0{"B0", {{s.skeleton.find_joint("root"), 0.6, {1.5, 8.0, 2.0}},
                         {s.skeleton.find_joint("chest"), 0.4, {1.0, -4.0, 2.2}}}};
  LayoutMarker b1{"B1", {{s.skeleton.find_joint("root"), 0.3, {3.0, -10.0, 1.0}},
                         {s.skeleton.find_joint("lshin"), 0.7, {0.5, 4.0, 1.5}}}};
  LayoutMarker b2{"B2", {{s.skeleton.find_joint("lthigh"), 0.3, {2.0, -14.0, 1.0}},
                         {s.skeleton.find_joint("lshin"), 0.7, {1.5, 0.5, 1.5}}}};
  s.layout.markers.push_back(b0);
  s.layout.markers.push_back(b1);
  s.layout.markers.push_back(b2);
  s.lab.scale = 0.05 * 1.03;
  s.lab.rotation = y_up_to_z_up() * Eigen::AngleAxisd(0.4, Vector3d(0.2, 0.3, 0.9).normalized()).toRotationMatrix();
  s.lab.translation = Vector3d(0.3, -1.2, 0.05);
  s.validate();
  return s;
}

// Attachment of `joint` in a layout marker, or nullptr.
const MarkerAttachment* find_attachment(const std::vector<MarkerAttachment>& a, int joint) {
  for (const auto& x : a)
    if (x.joint == joint) return &x;
  return nullptr;
}

double rotation_angle(const Matrix3d& a, const Matrix3d& b) {
  return Eigen::AngleAxisd(Matrix3d(a.transpose() * b)).angle();
}

TEST(Calibrate, RecoversAKnownSubjectExactly) {
  const Subject truth = make_subject();
  const Motion motion = make_motion(truth.skeleton, 400);
  const MarkerTake take = skin_markers(truth, motion);
  const Calibration cal = calibrate_from_motion(take, truth.skeleton, motion);

  EXPECT_NEAR(cal.subject.lab.scale, truth.lab.scale, 1e-6 * truth.lab.scale);
  EXPECT_LT(rotation_angle(cal.subject.lab.rotation, truth.lab.rotation), 1e-6);
  EXPECT_LT((cal.subject.lab.translation - truth.lab.translation).norm(), 1e-6);
  ASSERT_EQ(cal.subject.layout.num_markers(), truth.layout.num_markers());
  for (int m = 0; m < truth.layout.num_markers(); ++m) {
    const auto& want = truth.layout.markers[m];
    const auto& got = cal.subject.layout.markers[m];
    EXPECT_EQ(got.label, want.label);
    ASSERT_EQ(got.attachments.size(), want.attachments.size()) << want.label;
    for (const auto& w : want.attachments) {
      const MarkerAttachment* g = find_attachment(got.attachments, w.joint);
      ASSERT_NE(g, nullptr) << want.label << " should ride on " << truth.skeleton.joint(w.joint).name;
      if (want.label == "B2") {
        EXPECT_EQ(g->weight, 0.5);  // the parent-child convention; the fit below is still exact
        continue;
      }
      EXPECT_NEAR(g->weight, w.weight, 1e-6) << want.label;
      EXPECT_LT((g->offset - w.offset).norm(), 1e-6) << want.label;
    }
    EXPECT_LT(cal.report.markers[m].rms, 1e-7) << want.label;
    EXPECT_EQ(cal.report.markers[m].samples, 400);
  }
  EXPECT_LT(cal.report.rms, 1e-7) << cal.report.to_text(cal.subject);
  EXPECT_TRUE(cal.report.converged);
}

TEST(Calibrate, NoiseAndGapsGiveTheNoiseLevel) {
  const Subject truth = make_subject();
  const Motion motion = make_motion(truth.skeleton, 600);
  MarkerTake take = skin_markers(truth, motion);
  // Gaussian noise of sigma per coordinate and 20% of the samples missing.
  const double sigma = 0.002;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, sigma);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int f = 0; f < take.num_frames(); ++f) {
    for (int m = 0; m < take.num_markers(); ++m) {
      take.position(f, m) += Vector3d(noise(rng), noise(rng), noise(rng));
      if (u(rng) < 0.2) take.set_valid(f, m, false);
    }
  }
  const Calibration cal = calibrate_from_motion(take, truth.skeleton, motion);
  // The residual of a fit with few parameters per marker is the noise: sqrt(3) sigma per 3D point.
  EXPECT_NEAR(cal.report.rms, std::sqrt(3.0) * sigma, 0.1 * std::sqrt(3.0) * sigma);
  EXPECT_NEAR(cal.subject.lab.scale / truth.lab.scale, 1.0, 2e-3);
  EXPECT_LT(rotation_angle(cal.subject.lab.rotation, truth.lab.rotation), 2e-3);
  EXPECT_LT((cal.subject.lab.translation - truth.lab.translation).norm(), 3e-3);
  for (int m = 0; m < truth.layout.num_markers(); ++m) {
    const auto& want = truth.layout.markers[m];
    const auto& got = cal.subject.layout.markers[m];
    ASSERT_EQ(got.attachments.size(), want.attachments.size()) << want.label;
    for (const auto& w : want.attachments) {
      const MarkerAttachment* g = find_attachment(got.attachments, w.joint);
      ASSERT_NE(g, nullptr) << want.label;
      if (want.label == "B2") continue;  // parent-child: weight and offsets are a convention
      EXPECT_NEAR(g->weight, w.weight, 0.05) << want.label;
      // Offsets to within a few mm (skeleton units of 5 cm).
      EXPECT_LT(truth.lab.scale * (g->offset - w.offset).norm(), 0.005) << want.label;
    }
  }
}

TEST(Calibrate, FrameOffsetAndMismatch) {
  const Subject truth = make_subject();
  const Motion motion = make_motion(truth.skeleton, 300);
  const MarkerTake skinned = skin_markers(truth, motion);
  // The take starts 3 frames before the motion (take frame = motion frame + 3) and runs 2 longer.
  MarkerTake take(305, skinned.num_markers());
  take.labels = skinned.labels;
  for (int f = 0; f < 300; ++f)
    for (int m = 0; m < take.num_markers(); ++m) take.set(f + 3, m, skinned.position(f, m));
  try {
    calibrate_from_motion(take, truth.skeleton, motion);
    FAIL() << "mismatched frame counts must be an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("305 frames and the motion 300"), std::string::npos) << e.what();
  }
  CalibrateOptions o;
  o.frame_offset = 3;
  const Calibration cal = calibrate_from_motion(take, truth.skeleton, motion, o);
  EXPECT_LT(cal.report.rms, 1e-7);
  EXPECT_EQ(cal.report.frames, 300);
  EXPECT_NEAR(cal.subject.lab.scale, truth.lab.scale, 1e-6 * truth.lab.scale);
  o.frame_offset = 400;
  EXPECT_THROW(calibrate_from_motion(take, truth.skeleton, motion, o), Error);
}

TEST(Calibrate, NeverValidAndUnlabelledMarkers) {
  const Subject truth = make_subject();
  const Motion motion = make_motion(truth.skeleton, 200);
  const MarkerTake skinned = skin_markers(truth, motion);
  // Two extra columns: an unlabelled point and a marker that is never valid.
  MarkerTake take(200, skinned.num_markers() + 2);
  take.labels = skinned.labels;
  for (auto& l : take.labels) l = "sub:" + l;
  take.labels.push_back("*0");
  take.labels.push_back("sub:GONE");
  for (int f = 0; f < 200; ++f) {
    for (int m = 0; m < skinned.num_markers(); ++m) take.set(f, m, skinned.position(f, m));
    take.set(f, skinned.num_markers(), Vector3d(f * 0.01, 0, 0));
  }
  try {
    calibrate_from_motion(take, truth.skeleton, motion);
    FAIL() << "a never-valid marker must be an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("sub:GONE"), std::string::npos) << e.what();
  }
  CalibrateOptions o;
  o.skip_never_valid = true;
  const Calibration cal = calibrate_from_motion(take, truth.skeleton, motion, o);
  EXPECT_EQ(cal.subject.layout.num_markers(), truth.layout.num_markers());
  EXPECT_EQ(cal.subject.layout.markers[0].label, "M0");  // prefix stripped
  EXPECT_EQ(cal.report.skipped, (std::vector<std::string>{"*0", "sub:GONE"}));
  EXPECT_EQ(cal.report.diagnostics.warnings.size(), 2u);
  EXPECT_LT(cal.report.rms, 1e-7);
}

TEST(Calibrate, SkinnedResidualsAndMotionDifference) {
  const Subject truth = make_subject();
  const Motion motion = make_motion(truth.skeleton, 50);
  MarkerTake take = skin_markers(truth, motion);
  // Move one marker by 3 mm in every frame: its RMS is 3 mm, the total 3 mm / sqrt(markers).
  for (int f = 0; f < 50; ++f) take.position(f, 2) += Vector3d(0, 0.003, 0);
  const SkinnedResiduals r = skinned_residuals(truth, take, motion);
  EXPECT_NEAR(r.marker_rms[2], 0.003, 1e-12);
  EXPECT_NEAR(r.marker_rms[0], 0.0, 1e-12);
  EXPECT_NEAR(r.rms, 0.003 / std::sqrt(truth.layout.num_markers()), 1e-12);
  EXPECT_EQ(r.marker_samples[5], 50);
  // The root turned by 0.1 rad more about its first rotation axis: every global orientation differs
  // by a conjugate of that turn, i.e. by exactly 0.1 rad.
  Motion moved = motion;
  for (int f = 0; f < 50; ++f) moved.at(f, 3) += 0.1;  // root rz
  const MotionDifference d = compare_motions(truth.skeleton, motion, moved, 2.0);
  EXPECT_NEAR(d.mean_angle, 0.1, 1e-9);
  EXPECT_NEAR(d.max_angle, 0.1, 1e-9);
  EXPECT_NEAR(compare_motions(truth.skeleton, motion, motion, 2.0).mean_position, 0.0, 1e-15);
}

// The real take: Vicon's own solve (AMC) of a cleaned take skinned with the calibrated subject.
TEST(CalibrateReal, Cmu135FitsViconSolve) {
  KINREPAIR_REQUIRE_DATA();
  const auto dir = testing::data_file("takes/cmu-135_02");
  const MarkerTake take = read_marker_take(dir / "135_02.c3d");
  const SkeletonMotion sm = read_skeleton_motion(dir / "135_02.amc", dir / "135.asf");
  const Calibration cal = calibrate_from_motion(take, sm.skeleton, sm.motion);
  EXPECT_EQ(cal.subject.layout.num_markers(), 41);
  // Vicon's solve of this take is not tight: the head cluster is rigid (5 mm) and its orientation
  // follows the AMC head within 0.2 deg, but the pelvis markers' height in the root frame varies by
  // 6 cm with the depth of the martial-arts stance (the AMC root drops 15% more than the pelvis
  // markers), which leaves about 28 mm RMS for any rigid attachment (docs/calibration.md). Legs are
  // tight (ankles ~3 mm). 35 mm flags a wrong attachment, transform or frame alignment.
  EXPECT_LT(cal.report.rms, 0.035);
  // The scale agrees with the ASF's own unit (0.0254 / 0.45 m) to within 2%.
  EXPECT_NEAR(cal.subject.lab.scale / sm.skeleton.metres_per_unit(), 1.0, 0.02);
  // CMU labs are Z-up with Y-up skeletons (this one also turned 90 degrees about the vertical).
  EXPECT_GT((cal.subject.lab.rotation * Vector3d::UnitY()).z(), 0.999);
  // The head markers ride on the head.
  const int lfhd = cal.subject.layout.find("LFHD");
  ASSERT_GE(lfhd, 0);
  EXPECT_EQ(cal.subject.skeleton.joint(cal.subject.layout.markers[lfhd].attachments[0].joint).name, "head");
}

}  // namespace
}  // namespace kinrepair
