// The neural training data and the neural reference (tests/neural). Real-data tests skip without
// ../shared/data; the reference tests skip without the shipped model.
#include <cmath>
#include <cstdio>
#include <set>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/error.h"
#include "kinrepair/neural/features.h"
#include "kinrepair/neural/neural_reference.h"
#include "kinrepair/neural/training_data.h"
#include "kinrepair/skeleton/forward_kinematics.h"
#include "kinrepair/subject/skinning.h"
#include "kinrepair/synth/template_motion.h"
#include "test_support.h"

namespace kinrepair {
namespace {

std::vector<std::string> joint_names(const Subject& s) {
  std::vector<std::string> j;
  for (const Joint& x : s.skeleton.joints()) j.push_back(x.name);
  return j;
}

const std::vector<std::string> kTorso = {"C7", "T10", "CLAV", "STRN", "RBAC", "LFWT", "RFWT", "LBWT", "RBWT"};

TEST(NeuralData, SplitKeepsBenchmarkTakesOut) {
  if (!testing::have_data()) GTEST_SKIP() << "no data";
  const NeuralDataSplit split = neural_data_split(testing::data_dir());
  EXPECT_GT(split.train.size(), 100u);
  EXPECT_GT(split.validation.size(), 20u);
  std::set<std::string> train;
  for (const auto& f : split.train) train.insert(f.amc.string());
  for (const auto& f : split.validation) EXPECT_EQ(train.count(f.amc.string()), 0u) << f.amc;
  for (const auto* list : {&split.train, &split.validation}) {
    for (const auto& f : *list) {
      const std::string p = f.amc.string();
      EXPECT_EQ(p.find("takes"), std::string::npos) << p;
      EXPECT_EQ(p.find("135_02"), std::string::npos) << p;
      EXPECT_EQ(p.find("HDM_dg_06-03_03_120"), std::string::npos) << p;
      EXPECT_TRUE(std::filesystem::exists(f.asf)) << f.asf;
    }
  }
}

// Clean samples are geometrically consistent: a rigid marker is its joint's transform applied to its
// offset (no noise, offsets varied), in F; the torso frame puts the torso near its layout.
TEST(NeuralData, SamplesAreConsistentAndDeterministic) {
  if (!testing::have_data()) GTEST_SKIP() << "no data";
  const Subject tmpl = load_template("cmu41");
  const std::vector<std::string> joints = joint_names(tmpl);
  const std::filesystem::path dir = testing::data_dir() / "motions/cmu/09";
  const NeuralCorpus corpus = NeuralCorpus::load({{dir / "09.asf", dir / "09_12.amc"}}, joints, 4, 2);
  ASSERT_GT(corpus.frames.size(), 50u);
  NeuralSampleOptions o;
  o.noise_m = 0.0;
  const NeuralPlacement placement = NeuralPlacement::from_subjects(tmpl, {}, joints);
  for (const auto& s : placement.sigma) EXPECT_GE(s.minCoeff(), 0.015f - 1e-7f);
  const NeuralSampler sampler(corpus, placement, kTorso, o);
  const int n = 200, ni = sampler.num_inputs(), no = sampler.num_outputs(), m = sampler.num_markers();
  std::vector<float> in(static_cast<std::size_t>(n) * ni), out(static_cast<std::size_t>(n) * no);
  sampler.sample(5, n, in.data(), out.data(), 1, 0);
  int checked = 0;
  for (int i = 0; i < n; ++i) {
    const float* x = in.data() + static_cast<std::size_t>(i) * ni;
    const float* y = out.data() + static_cast<std::size_t>(i) * no;
    for (int k = 0; k < m; ++k) {
      const auto& att = placement.attachments[static_cast<std::size_t>(k)];
      if (att.size() != 1) continue;
      const RigidTransform g = floats_to_transform(y + 12 * att[0].joint);
      const Eigen::Vector3d z(x[3 * m + 3 * k], x[3 * m + 3 * k + 1], x[3 * m + 3 * k + 2]);
      const Eigen::Vector3d p(x[3 * k], x[3 * k + 1], x[3 * k + 2]);
      EXPECT_LT((g.apply(z) - p).norm(), 1e-5);
      ++checked;
    }
    // The torso sits near its mean layout in F (a few cm).
    for (std::size_t t = 0; t < kTorso.size(); ++t) {
      const int k = sampler.torso_indices()[t];
      const Eigen::Vector3d p(x[3 * k], x[3 * k + 1], x[3 * k + 2]);
      EXPECT_LT((p - sampler.torso_layout()[t]).norm(), 0.12) << kTorso[t];
    }
  }
  EXPECT_GT(checked, 1000);
  // Deterministic and independent of the thread count; corrupted samples differ and have zeros.
  std::vector<float> in2(in.size()), out2(out.size());
  sampler.sample(5, n, in2.data(), out2.data(), 2, 0);
  EXPECT_EQ(in, in2);
  EXPECT_EQ(out, out2);
  sampler.sample(5, n, in2.data(), out2.data(), 2, 1);
  EXPECT_NE(in, in2);
  int zeros = 0;
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < m; ++k) {
      const float* p = in2.data() + static_cast<std::size_t>(i) * ni + 3 * k;
      zeros += p[0] == 0.0f && p[1] == 0.0f && p[2] == 0.0f;
    }
  EXPECT_GT(zeros, n * m / 100);
}

struct SyntheticTake {
  Subject subject;
  MarkerTake take;
  JointTrajectory truth;
  Motion truth_motion;  // its channels (the reference's `ordinary`)
};

SyntheticTake synthetic_take(int frames) {
  SyntheticTake s;
  s.subject = load_template("cmu41");
  synth::TemplateMotionOptions o;
  o.frames = frames;
  const Motion motion = synth::make_template_motion(s.subject, o);
  s.take = skin_markers(s.subject, motion);
  s.truth = joint_trajectory(s.subject.skeleton, motion);
  s.truth_motion = motion;
  return s;
}

double mean_marker_error(const MarkerTake& a, const MarkerTake& b) {
  double sum = 0.0;
  int n = 0;
  for (int f = 0; f < a.num_frames(); ++f)
    for (int k = 0; k < a.num_markers(); ++k) {
      if (!b.valid(f, k)) continue;
      sum += (a.position(f, k) - b.position(f, k)).norm();
      ++n;
    }
  return sum / std::max(1, n);
}

// The shipped model on a clean synthetic take of the cmu41 subject: markers rebuilt from the reference
// lie near the observed ones, joints near the truth.
TEST(NeuralReference, CleanSyntheticTake) {
  if (!std::filesystem::exists(default_model_path("cmu41"))) GTEST_SKIP() << "no shipped model";
  const SyntheticTake s = synthetic_take(480);
  const NeuralReference ref = NeuralReference::with_default_model("cmu41");
  const MarkerMatch match = match_markers(s.subject.layout, s.take);
  const JointTrajectory t = ref.solve(s.subject, s.take, match, &s.truth_motion, {2, {}}).globals;
  ASSERT_EQ(t.num_frames(), 480);
  ASSERT_EQ(t.num_joints(), s.subject.skeleton.num_joints());
  const MarkerTake rebuilt = rebuild_markers(s.subject, t, s.take.rate);
  const double err = mean_marker_error(rebuilt, s.take);
  double joint_err = 0.0;
  for (int f = 0; f < t.num_frames(); ++f)
    for (int j = 0; j < t.num_joints(); ++j)
      joint_err += (t.at(f, j).translation - s.truth.at(f, j).translation).norm();
  joint_err *= s.subject.lab.scale / (t.num_frames() * t.num_joints());
  std::printf("neural reference on the clean synthetic take: markers %.2f cm, joints %.2f cm\n", 100 * err,
              100 * joint_err);
  // Regression guards of the shipped (small, CPU-trained) model: measured 7.8 cm and 6.1 cm (docs/neural.md).
  EXPECT_LT(err, 0.10);
  EXPECT_LT(joint_err, 0.08);
  for (int f = 0; f < t.num_frames(); ++f)
    for (int j = 0; j < t.num_joints(); ++j) {
      const RigidTransform g = t.at(f, j);
      EXPECT_NEAR(g.rotation.determinant(), 1.0, 1e-6);
      ASSERT_TRUE(g.translation.allFinite());
    }
}

// Frames whose torso markers are all missing take F from the nearest frame; a subject without the
// model's markers or joints is refused; no torso markers at all is an Error.
TEST(NeuralReference, MissingTorsoAndWrongSubjects) {
  if (!std::filesystem::exists(default_model_path("cmu41"))) GTEST_SKIP() << "no shipped model";
  SyntheticTake s = synthetic_take(240);
  const NeuralReference ref = NeuralReference::with_default_model("cmu41");
  const MarkerMatch match = match_markers(s.subject.layout, s.take);
  for (int f = 100; f < 110; ++f)
    for (const std::string& label : kTorso) s.take.set_valid(f, s.take.find_marker(label), false);
  const JointTrajectory t = ref.solve(s.subject, s.take, match, &s.truth_motion, {2, {}}).globals;
  const MarkerTake rebuilt = rebuild_markers(s.subject, t, s.take.rate);
  EXPECT_LT(mean_marker_error(rebuilt, s.take), 0.10);
  for (int f = 0; f < t.num_frames(); ++f)
    for (int j = 0; j < t.num_joints(); ++j) ASSERT_TRUE(t.at(f, j).translation.allFinite());

  Subject renamed = s.subject;
  renamed.layout.markers[0].label = "XXXX";
  EXPECT_THROW(ref.solve(renamed, s.take, match_markers(renamed.layout, s.take, {true}), &s.truth_motion, {2, {}}), Error);
  MarkerTake no_torso = s.take;
  for (int f = 0; f < no_torso.num_frames(); ++f)
    for (const std::string& label : kTorso) no_torso.set_valid(f, no_torso.find_marker(label), false);
  EXPECT_THROW(ref.solve(s.subject, no_torso, match, &s.truth_motion, {2, {}}), Error);
}

}  // namespace
}  // namespace kinrepair
