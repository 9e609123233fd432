// Takes made from a template and a motion (synth/template_motion.h, `kinrepair synth --template`):
// ground truth for marker sets other than cmu41.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/error.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/synth/template_motion.h"
#include "test_support.h"

namespace kinrepair {
namespace {

// Largest change over the take of the distance between two markers (metres).
double distance_spread(const MarkerTake& take, int a, int b) {
  double lo = 1e9, hi = -1e9;
  for (int f = 0; f < take.num_frames(); ++f) {
    const double d = (take.position(f, a) - take.position(f, b)).norm();
    lo = std::min(lo, d);
    hi = std::max(hi, d);
  }
  return hi - lo;
}

int column(const MarkerTake& take, const std::string& label) {
  const auto it = std::find(take.labels.begin(), take.labels.end(), label);
  EXPECT_NE(it, take.labels.end()) << label;
  return static_cast<int>(it - take.labels.begin());
}

// The take as written and read back: the template's labels, the frames, every sample valid, markers
// on one bone at constant distances, markers on different bones not.
void check_take(const MarkerTake& take, const Subject& subject, int frames) {
  ASSERT_EQ(take.num_markers(), subject.layout.num_markers());
  for (int m = 0; m < take.num_markers(); ++m) EXPECT_EQ(take.labels[m], subject.layout.markers[m].label);
  EXPECT_EQ(take.num_frames(), frames);
  for (int f = 0; f < take.num_frames(); ++f)
    for (int m = 0; m < take.num_markers(); ++m) ASSERT_TRUE(take.valid(f, m)) << f << " " << m;
}

TEST(TemplateTake, PigFullOnTheProceduralWalk) {
  const Subject s = load_template("pig-full");
  synth::TemplateMotionOptions mo;
  mo.frames = 360;
  const MarkerTake take = synth::make_template_take(s, synth::make_template_motion(s, mo), 0.0, 1);
  check_take(take, s, 360);
  // Pelvis markers ride on the root alone: their distances stay put; a pelvis and a shank marker's do not.
  EXPECT_LT(distance_spread(take, column(take, "LASI"), column(take, "RPSI")), 1e-9);
  EXPECT_LT(distance_spread(take, column(take, "LKNE"), column(take, "LTIB")), 1e-9);
  EXPECT_GT(distance_spread(take, column(take, "LASI"), column(take, "LTIB")), 0.02);
  // The walk moves the body forward about 1.2 m/s x 3 s.
  const Eigen::Vector3d first = take.position(0, column(take, "SACR")), last = take.position(359, column(take, "SACR"));
  EXPECT_NEAR((last - first).norm(), 1.2 * 359 / 120.0, 0.5);
}

TEST(TemplateTake, NoiseHasTheAskedSpreadAndDependsOnTheSeed) {
  const Subject s = load_template("cluster-lower");
  synth::TemplateMotionOptions mo;
  mo.frames = 200;
  const Motion m = synth::make_template_motion(s, mo);
  const MarkerTake clean = synth::make_template_take(s, m, 0.0, 1);
  const MarkerTake noisy = synth::make_template_take(s, m, 0.001, 1);
  const MarkerTake other = synth::make_template_take(s, m, 0.001, 2);
  double sum = 0;
  long n = 0;
  for (int f = 0; f < clean.num_frames(); ++f)
    for (int k = 0; k < clean.num_markers(); ++k) {
      sum += (noisy.position(f, k) - clean.position(f, k)).squaredNorm();
      n += 3;
    }
  EXPECT_NEAR(std::sqrt(sum / n), 0.001, 0.0001);
  EXPECT_NE(noisy.position(5, 3), other.position(5, 3));
  EXPECT_THROW(synth::make_template_take(s, m, -1.0, 1), Error);
}

TEST(TemplateTake, RetargetCopiesChannelsByJointName) {
  KINREPAIR_REQUIRE_DATA();
  const SkeletonMotion sm = read_skeleton_motion(testing::data_file("motions/cmu/07/07_01-walk.amc"),
                                                 testing::data_file("motions/cmu/07/07.asf"));
  const Subject s = load_template("cluster-lower");
  const Motion m = synth::retarget_by_name(sm.skeleton, sm.motion, s.skeleton);
  ASSERT_EQ(m.num_frames, sm.motion.num_frames);
  ASSERT_EQ(m.num_channels, s.skeleton.num_channels());
  // A knee channel is the source's value (clamped into the template's limits).
  const int tj = s.skeleton.find_joint("ltibia"), fj = sm.skeleton.find_joint("ltibia");
  const int tc = s.skeleton.joint(tj).first_channel, fc = sm.skeleton.joint(fj).first_channel;
  ASSERT_EQ(s.skeleton.joint(tj).channels[0], sm.skeleton.joint(fj).channels[0]);
  const ChannelLimit& lim = s.skeleton.channel_limit(tc);
  for (int f = 0; f < m.num_frames; f += 37)
    EXPECT_DOUBLE_EQ(m.at(f, tc), std::clamp(sm.motion.at(f, fc), lim.lo, lim.hi)) << f;
  // Root translation scaled by the leg-length ratio.
  auto leg = [](const Skeleton& sk) {
    return sk.joint(sk.find_joint("ltibia")).offset.norm() + sk.joint(sk.find_joint("lfoot")).offset.norm();
  };
  const double ratio = leg(s.skeleton) / leg(sm.skeleton);
  auto tx = [](const Skeleton& sk) {
    const auto& ch = sk.joint(0).channels;
    return static_cast<int>(std::find(ch.begin(), ch.end(), Dof::kTx) - ch.begin());
  };
  ASSERT_LT(tx(s.skeleton), s.skeleton.joint(0).num_channels());
  EXPECT_NEAR(m.at(100, tx(s.skeleton)), sm.motion.at(100, tx(sm.skeleton)) * ratio, 1e-9);
  EXPECT_THROW(synth::retarget_by_name(s.skeleton, sm.motion, s.skeleton), Error);
}

TEST(TemplateTake, RetargetRefusesAMotionWithOtherJointNames) {
  KINREPAIR_REQUIRE_DATA();
  // CMU's BVH conversions name the joints "Hips", "LeftUpLeg", ...: nothing but the root would move.
  const SkeletonMotion sm = read_skeleton_motion(testing::data_file("motions/cmu/bvh/02_01.bvh"), {});
  try {
    synth::retarget_by_name(sm.skeleton, sm.motion, load_template("pig-full").skeleton);
    FAIL() << "a motion with other joint names must be an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("matched by name"), std::string::npos) << e.what();
  }
}

TEST(TemplateTake, CliMakesAClusterTakeFromACmuMotion) {
  KINREPAIR_REQUIRE_DATA();
  testing::TempDir dir;
  const auto out = dir / "clusters.c3d";
  const auto r = testing::run_cli("synth --template cluster-lower --noise 0 --frames 240 --motion " +
                                  testing::quoted(testing::data_file("motions/cmu/07/07_01-walk.amc")) +
                                  " --skeleton " + testing::quoted(testing::data_file("motions/cmu/07/07.asf")) +
                                  " -o " + testing::quoted(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const MarkerTake take = read_marker_take(out);
  const Subject s = load_template("cluster-lower");
  check_take(take, s, 240);
  EXPECT_DOUBLE_EQ(take.rate, 120.0);
  // A thigh plate is rigid (C3D floats in mm: well under 0.1 mm), its corners 10 cm apart diagonally;
  // the thigh and shank plates move against each other as the knee bends.
  const int t1 = column(take, "L_THIGH_1"), t4 = column(take, "L_THIGH_4"), s1 = column(take, "L_SHANK_1");
  EXPECT_LT(distance_spread(take, t1, t4), 1e-4);
  EXPECT_NEAR((take.position(0, t1) - take.position(0, t4)).norm(), 0.10, 1e-4);
  EXPECT_GT(distance_spread(take, t1, s1), 0.01);
}

TEST(TemplateTake, CliRejectsBadRequests) {
  testing::TempDir dir;
  const auto out = testing::quoted(dir / "x.c3d");
  auto r = testing::run_cli("synth --template no-such-set -o " + out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("unknown template 'no-such-set'"), std::string::npos) << r.err;
  r = testing::run_cli("synth --template pig-full --motion missing.amc --skeleton missing.asf -o " + out);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("missing.a"), std::string::npos) << r.err;
  r = testing::run_cli("synth --motion x.amc -o " + out);  // --motion needs --template
  EXPECT_NE(r.exit_code, 0);
}

}  // namespace
}  // namespace kinrepair
