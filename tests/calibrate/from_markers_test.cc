// Calibration from markers alone: a synthetic person made from the cmu41 template (known bone scales
// and offsets), gaps, bad input, and a real take of another person than the template's.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include "kinrepair/calibrate/from_markers.h"
#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/subject/skinning.h"
#include "kinrepair/templates/builtin.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using Eigen::Vector3d;

#define REQUIRE_CMU41_TEMPLATE()                                                                 \
  do {                                                                                           \
    const auto names = builtin_template_names();                                                 \
    if (std::find(names.begin(), names.end(), "cmu41") == names.end())                           \
      GTEST_SKIP() << "templates/cmu41.json is not built in";                                    \
  } while (0)

struct Truth {
  Subject subject;
  std::vector<double> scale;  // per joint
};

// The template with left/right-symmetric bone scales in [0.9, 1.1] (a joint's scale multiplies its
// children's offsets, its end site and its markers' offsets, as the calibration models it) and every
// attachment moved by 1-2 cm in a random direction.
Truth make_truth(const Subject& tmpl, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.9, 1.1), len(0.01, 0.02);
  std::normal_distribution<double> n(0, 1);
  const Skeleton& sk = tmpl.skeleton;
  Truth t;
  t.scale.assign(static_cast<std::size_t>(sk.num_joints()), 1.0);
  for (int j = 0; j < sk.num_joints(); ++j) {
    const std::string& name = sk.joint(j).name;
    const int mirror = name[0] == 'r' ? sk.find_joint("l" + name.substr(1)) : -1;
    t.scale[j] = mirror >= 0 ? t.scale[mirror] : u(rng);
  }
  std::vector<Joint> joints = sk.joints();
  for (int j = 0; j < sk.num_joints(); ++j) {
    if (joints[j].parent >= 0) joints[j].offset *= t.scale[joints[j].parent];
    if (joints[j].end_site) *joints[j].end_site *= t.scale[j];
  }
  t.subject = tmpl;
  t.subject.skeleton = Skeleton(std::move(joints), sk.metres_per_unit());
  for (auto& m : t.subject.layout.markers)
    for (auto& a : m.attachments) {
      const Vector3d dir = Vector3d(n(rng), n(rng), n(rng)).normalized();
      a.offset = t.scale[a.joint] * a.offset + dir * len(rng) / tmpl.lab.scale;
    }
  return t;
}

// Random poses: every rotation within its limits and within +-0.6 rad of zero (knees and elbows
// bend one way only, so the window is clamped into the limits), the root turned and moved freely.
Motion random_motion(const Skeleton& sk, int frames, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  Motion m(frames, sk.num_channels(), 1.0 / 120);
  for (int f = 0; f < frames; ++f)
    for (int c = 0; c < sk.num_channels(); ++c) {
      const ChannelLimit& l = sk.channel_limit(c);
      if (sk.channel_joint(c) == 0) {
        m.at(f, c) = is_translation(sk.channel_dof(c)) ? 20.0 * (u(rng) - 0.5) : 0.6 * (u(rng) - 0.5);
        continue;
      }
      const double lo = std::max(l.lo, -0.6), hi = std::min(l.hi, 0.6);
      m.at(f, c) = lo < hi ? lo + (hi - lo) * u(rng) : std::clamp(0.0, l.lo, l.hi);
    }
  return m;
}

TEST(CalibFromMarkers, RecoversBoneScalesAndFitFromTheTemplate) {
  REQUIRE_CMU41_TEMPLATE();
  const Subject tmpl = load_template("cmu41");
  const Truth truth = make_truth(tmpl, 3);
  MarkerTake take = skin_markers(truth.subject, random_motion(tmpl.skeleton, 60, 5));
  // Gaps: 10 % of the samples at random and one marker missing for a third of the take.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  for (int f = 0; f < take.num_frames(); ++f)
    for (int m = 0; m < take.num_markers(); ++m)
      if (u(rng) < 0.1 || (m == 7 && f < 20)) take.set_valid(f, m, false);

  MarkerCalibrateOptions options;
  options.min_valid_fraction = 0.7;
  const TemplateCalibration cal = calibrate_from_markers(take, tmpl, options);
  const TemplateCalibrationReport& r = cal.report;
  ASSERT_GE(r.frames.size(), 30u);
  // Exact data: what is left is the regularisation's pull towards the template (weak by design) and
  // pose/offset trade-offs the sample does not pin: well under the 1-2 cm the offsets moved.
  EXPECT_GT(r.template_rms, 0.01) << r.to_text();
  EXPECT_LT(r.rms, 0.002) << r.to_text();
  // The long bones, which many markers see, come back to within 3.5 % (their true scales are
  // 0.9-1.1, the template's 1.0): the offsets moved by 1-2 cm, and 1.5 cm along a ~42 cm femur is
  // indistinguishable from a 3.5 % longer bone, so the split between the two is only pinned that
  // far. (GCC and clang builds land 0.02-0.026 from the truth on different bones.)
  for (const char* name : {"lfemur", "ltibia", "lhumerus", "lradius", "lowerback", "upperback"}) {
    const int j = tmpl.skeleton.find_joint(name);
    ASSERT_GE(j, 0) << name;
    EXPECT_NEAR(r.bone_scale[j], truth.scale[j], 0.035) << name << "\n" << r.to_text();
  }
  // The subject solves a fresh take of the same person (other poses, no gaps) to the same accuracy.
  const MarkerTake fresh = skin_markers(truth.subject, random_motion(tmpl.skeleton, 30, 9));
  SolveOptions cold;  // unrelated random poses: every frame its own robust cold start
  cold.chunk_frames = 1;
  cold.warmup_frames = 0;
  const SolveResult solved = solve_take(cal.subject, fresh, cold);
  EXPECT_LT(solved.summary.marker_rms, 0.003) << solved.summary.to_string();
}

TEST(CalibFromMarkers, TooFewWellCoveredFramesIsAnError) {
  REQUIRE_CMU41_TEMPLATE();
  const Subject tmpl = load_template("cmu41");
  MarkerTake take = skin_markers(tmpl, random_motion(tmpl.skeleton, 30, 1));
  // Half the markers gone in all but 5 frames.
  for (int f = 5; f < take.num_frames(); ++f)
    for (int m = 0; m < take.num_markers(); m += 2) take.set_valid(f, m, false);
  try {
    calibrate_from_markers(take, tmpl);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("only 5 sample frames"), std::string::npos) << e.what();
  }
}

TEST(CalibFromMarkers, LabelsNotMatchingTheTemplateAreAnError) {
  REQUIRE_CMU41_TEMPLATE();
  const Subject tmpl = load_template("cmu41");
  MarkerTake take = skin_markers(tmpl, random_motion(tmpl.skeleton, 30, 1));
  for (int m = 0; m < take.num_markers(); ++m)
    if (m % 4 != 0) take.labels[m] = "X" + std::to_string(m);
  try {
    calibrate_from_markers(take, tmpl);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("only 11 of the template's 41 markers"), std::string::npos) << msg;
    EXPECT_NE(msg.find(tmpl.layout.markers[1].label), std::string::npos) << msg;
  }
  MarkerCalibrateOptions bad;
  bad.sample_frames = 0;
  EXPECT_THROW(calibrate_from_markers(take, tmpl, bad), Error);
}

// 01_01 (subject 01, gaps, RBAC never valid) from the template of subject 135: the whole take solved
// with the calibrated subject fits far better than with the bare template (38.5 mm, docs).
TEST(CalibFromMarkers, RealTake0101SolvesMuchBetterAfterCalibration) {
  REQUIRE_CMU41_TEMPLATE();
  KINREPAIR_REQUIRE_DATA();
  const Subject tmpl = load_template("cmu41");
  const MarkerTake take = read_marker_take(testing::data_file("takes/cmu-01_01/01_01.c3d"));
  const TemplateCalibration cal = calibrate_from_markers(take, tmpl);
  SolveOptions so;
  so.allow_missing_markers = true;
  const SolveResult solved = solve_take(cal.subject, take, so);
  EXPECT_LT(solved.summary.marker_rms, 0.015) << solved.summary.to_string() << "\n" << cal.report.to_text();
}

}  // namespace
}  // namespace kinrepair
