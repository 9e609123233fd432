// The repair pipeline: interval filling (known answers), detection bookkeeping, outlier removal,
// smoothing, and the whole method on a synthetic take with known truth and on real takes.
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "kinrepair/calibrate/from_markers.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/repair/reference.h"
#include "kinrepair/repair/repair.h"
#include "kinrepair/eval/repair_methods.h"
#include "kinrepair/fill/fill.h"
#include "kinrepair/subject/skinning.h"
#include "repair/fill_steps.h"
#include "repair/reference_steps.h"
#include "test_support.h"

namespace kinrepair {
namespace {

// One marker moving on a smooth curve; frames [first, last] invalid; X̂ = X + offset(t).
struct OneMarker {
  MarkerTake x;
  std::vector<Eigen::Vector3d> truth, rebuilt;
  std::vector<std::uint8_t> bad;
};

OneMarker one_marker(int n, int first, int last, const std::function<Eigen::Vector3d(int)>& offset) {
  OneMarker o;
  o.x.resize(n, 1);
  o.x.labels = {"M"};
  o.x.rate = 100.0;
  o.bad.assign(static_cast<std::size_t>(n), 0);
  for (int f = 0; f < n; ++f) {
    const double t = f / 100.0;
    const Eigen::Vector3d p(std::sin(t), 0.3 * t * t, 1.0 + 0.1 * std::cos(3 * t));
    o.truth.push_back(p);
    o.rebuilt.push_back(p + offset(f));
    if (f >= first && f <= last) {
      o.bad[f] = 1;
    } else {
      o.x.set(f, 0, p);
    }
  }
  return o;
}

RepairInterval interval(int first, int last) {
  RepairInterval r;
  r.marker = 0;
  r.first = first;
  r.last = last;
  return r;
}

double max_error(const MarkerTake& out, const std::vector<Eigen::Vector3d>& truth, int first, int last) {
  double e = 0;
  for (int f = first; f <= last; ++f) e = std::max(e, (out.position(f, 0) - truth[f]).norm());
  return e;
}

TEST(RepairFill, ConstantOffsetIsRemovedExactlyByEveryBlend) {
  for (BlendKind blend : {BlendKind::kCubic, BlendKind::kQuintic}) {
    OneMarker o = one_marker(200, 80, 120, [](int) { return Eigen::Vector3d(0.03, -0.02, 0.01); });
    IntervalFillOptions opt;
    opt.blend = blend;
    opt.interpolate_frames = 0;  // the paper's blend alone
    MarkerTake out = o.x;
    RepairInterval iv = interval(80, 120);
    fill_interval(o.x, o.rebuilt, 0, o.bad, iv, opt, o.x.rate, out);
    EXPECT_LT(max_error(out, o.truth, 80, 120), 1e-12) << blend_name(blend);
    for (int f = iv.first; f <= iv.last; ++f) EXPECT_TRUE(out.valid(f, 0));
  }
}

TEST(RepairFill, LinearlyDriftingOffsetIsRemovedExactlyByTheCubicBlend) {
  // Offset a + b t: the border offsets and their (unclamped) velocities describe it exactly, and a cubic
  // Hermite reproduces a linear function.
  OneMarker o = one_marker(200, 60, 140, [](int f) { return Eigen::Vector3d(0.01 + 2e-4 * f, -1e-4 * f, 0.0); });
  IntervalFillOptions opt;
  opt.search_window = 0;
  opt.interpolate_frames = 0;  // the paper's blend alone
  opt.max_velocity_offset_m_per_s = 0.5;  // the drift is 0.02 m/s: not clamped
  MarkerTake out = o.x;
  RepairInterval iv = interval(60, 140);
  fill_interval(o.x, o.rebuilt, 0, o.bad, iv, opt, o.x.rate, out);
  EXPECT_LT(max_error(out, o.truth, 60, 140), 1e-12);
}

TEST(RepairFill, AnOffsetFixedToTheTurningBoneIsRemovedExactlyInTheJointFrame) {
  // The reference places the marker 3 cm off along the bone's x axis while the bone turns 120 degrees
  // about z through the interval (a misplaced marker on a swinging forearm). In the joint's frame the
  // offset is constant and the blend removes it exactly; blended in lab axes it keeps pointing the same
  // way: mid-interval it holds the mean of the two border offsets, 1.5 cm from the true one.
  std::vector<Eigen::Matrix3d> rotation;
  for (int f = 0; f < 200; ++f)
    rotation.push_back(Eigen::AngleAxisd(2.0 * std::numbers::pi / 3.0 * std::clamp((f - 80) / 40.0, 0.0, 1.0),
                                         Eigen::Vector3d::UnitZ()).toRotationMatrix());
  const Eigen::Vector3d local(0.03, 0.0, 0.0);
  OneMarker o = one_marker(200, 80, 120, [&](int f) { return Eigen::Vector3d(rotation[f] * local); });
  IntervalFillOptions opt;
  opt.interpolate_frames = 0;  // the paper's blend alone
  MarkerTake in_joint = o.x, in_lab = o.x;
  RepairInterval a = interval(80, 120), b = interval(80, 120);
  fill_interval(o.x, o.rebuilt, 0, o.bad, a, opt, o.x.rate, in_joint, &rotation);
  fill_interval(o.x, o.rebuilt, 0, o.bad, b, opt, o.x.rate, in_lab);
  EXPECT_LT(max_error(in_joint, o.truth, 80, 120), 1e-12);
  EXPECT_GT(max_error(in_lab, o.truth, 80, 120), 0.014);
  // At a clip end the one border's offset is held in the joint frame too.
  OneMarker end = one_marker(200, 80, 199, [&](int f) { return Eigen::Vector3d(rotation[f] * local); });
  MarkerTake held = end.x;
  RepairInterval c = interval(80, 199);
  fill_interval(end.x, end.rebuilt, 0, end.bad, c, opt, end.x.rate, held, &rotation);
  EXPECT_LT(max_error(held, end.truth, 80, 199), 1e-12);
}

TEST(RepairFill, VelocityOffsetsAreClamped) {
  // A steep drift (0.01 m/frame = 1 m/s at 100 Hz) clamped to 0.5 m/s: the fill still meets X at both
  // borders but no longer follows the drift's slope there.
  OneMarker o = one_marker(200, 60, 140, [](int f) { return Eigen::Vector3d(0.01 * f, 0, 0); });
  IntervalFillOptions opt;
  opt.search_window = 0;
  opt.interpolate_frames = 0;  // the paper's blend alone
  opt.max_velocity_offset_m_per_s = 0.5;
  MarkerTake out = o.x;
  RepairInterval iv = interval(60, 140);
  fill_interval(o.x, o.rebuilt, 0, o.bad, iv, opt, o.x.rate, out);
  EXPECT_GT(max_error(out, o.truth, 60, 140), 1e-4);
  // Continuity at the borders: the first filled frame is close to the last real one.
  EXPECT_LT((out.position(60, 0) - o.truth[60]).norm(), 0.02);
  EXPECT_LT((out.position(140, 0) - o.truth[140]).norm(), 0.02);
}

TEST(RepairFill, IntervalAtTheClipStartHoldsTheEndBordersOffset) {
  OneMarker o = one_marker(100, 0, 30, [](int f) { return Eigen::Vector3d(0.05, 0, 0.001 * f); });
  MarkerTake out = o.x;
  RepairInterval iv = interval(0, 30);
  IntervalFillOptions opt;
  opt.search_window = 0;
  opt.interpolate_frames = 0;
  opt.interpolate_frames = 0;  // the paper's blend alone
  fill_interval(o.x, o.rebuilt, 0, o.bad, iv, opt, o.x.rate, out);
  // Offset at frame 31 is (0.05, 0, 0.031); held, so frame t is off by 0.001 (t - 31) in z only.
  for (int f = 0; f <= 30; ++f) {
    const Eigen::Vector3d e = out.position(f, 0) - o.truth[f];
    EXPECT_NEAR(e.x(), 0.0, 1e-12);
    EXPECT_NEAR(e.z(), 0.001 * (f - 31), 1e-12);
  }
}

TEST(RepairFill, MarkerNeverValidGetsTheReferenceAsIs) {
  OneMarker o = one_marker(50, 0, 49, [](int) { return Eigen::Vector3d(0.04, 0, 0); });
  MarkerTake out = o.x;
  RepairInterval iv = interval(0, 49);
  fill_interval(o.x, o.rebuilt, 0, o.bad, iv, {}, o.x.rate, out);
  for (int f = 0; f < 50; ++f) EXPECT_EQ(out.position(f, 0), o.rebuilt[f]);
}

TEST(RepairFill, ShortIntervalsLeanOnTheObservedTrajectory) {
  // A reference 3 cm off with a wobble: for a 5-frame interval the fill follows the real path's own
  // interpolation (error of a cubic over 7 frames of a smooth curve: far below a millimetre), for a
  // 200-frame one the reference's shape (the wobble stays).
  auto wobble = [](int f) { return Eigen::Vector3d(0.03 + 0.01 * std::sin(0.3 * f), 0, 0); };
  OneMarker shortgap = one_marker(300, 100, 104, wobble), longgap = one_marker(300, 50, 249, wobble);
  IntervalFillOptions opt;
  opt.search_window = 0;
  MarkerTake a = shortgap.x, b = longgap.x;
  RepairInterval ia = interval(100, 104), ib = interval(50, 249);
  fill_interval(shortgap.x, shortgap.rebuilt, 0, shortgap.bad, ia, opt, 100.0, a);
  fill_interval(longgap.x, longgap.rebuilt, 0, longgap.bad, ib, opt, 100.0, b);
  EXPECT_LT(max_error(a, shortgap.truth, 100, 104), 0.002);
  EXPECT_GT(max_error(b, longgap.truth, 50, 249), 0.005);
  opt.interpolate_frames = 0;
  MarkerTake c = shortgap.x;
  RepairInterval ic = interval(100, 104);
  fill_interval(shortgap.x, shortgap.rebuilt, 0, shortgap.bad, ic, opt, 100.0, c);
  EXPECT_GT(max_error(c, shortgap.truth, 100, 104), max_error(a, shortgap.truth, 100, 104));
}

TEST(RepairFill, BorderSearchMovesTheBorderToWhereVelocitiesAgree) {
  // The offset is constant except for a bump in the 3 frames before the interval: the search (window 4)
  // moves the start border out past the bump, and the fill is exact again.
  OneMarker o = one_marker(200, 80, 120, [](int f) {
    return Eigen::Vector3d(0.02 + ((f >= 77 && f <= 79) ? 0.004 * (f - 76) : 0.0), 0, 0);
  });
  MarkerTake out = o.x;
  RepairInterval iv = interval(80, 120);
  IntervalFillOptions search;
  search.search_window = 4;  // off by default (measured, docs/notes/repair-experiments.md)
  fill_interval(o.x, o.rebuilt, 0, o.bad, iv, search, o.x.rate, out);
  EXPECT_LT(iv.first, 80);
  EXPECT_GE(iv.first, 76);
  // Without the search the borders stay where they are.
  RepairInterval fixed = interval(80, 120);
  fill_interval(o.x, o.rebuilt, 0, o.bad, fixed, {}, o.x.rate, out);
  EXPECT_EQ(fixed.first, 80);
  EXPECT_EQ(fixed.last, 120);
}

TEST(RepairIntervals, PaddingMergingAndReasons) {
  const int n = 60;
  FrameGrid<std::uint8_t> bad(n, 1, 0), reason(n, 1, 0), observed(n, 1, 1);
  for (int f = 10; f <= 12; ++f) bad(f, 0) = 1, reason(f, 0) = static_cast<std::uint8_t>(IntervalReason::kJointDisagreement);
  for (int f = 18; f <= 20; ++f)
    bad(f, 0) = 1, observed(f, 0) = 0, reason(f, 0) = static_cast<std::uint8_t>(IntervalReason::kMissing);
  for (int f = 40; f <= 41; ++f) bad(f, 0) = 1, reason(f, 0) = static_cast<std::uint8_t>(IntervalReason::kFarFromReference);
  IntervalFillOptions opt;
  opt.padding_frames = 1;
  opt.merge_gap_frames = 4;
  const auto iv = make_intervals(bad, reason, observed, {7}, opt);
  ASSERT_EQ(iv.size(), 2u);
  // [9, 13] and [17, 21] are 3 frames apart: merged, reason the highest priority (missing).
  EXPECT_EQ(iv[0].marker, 7);
  EXPECT_EQ(iv[0].first, 9);
  EXPECT_EQ(iv[0].last, 21);
  EXPECT_EQ(iv[0].reason, IntervalReason::kMissing);
  EXPECT_EQ(iv[0].frames_missing, 3);
  EXPECT_EQ(iv[1].first, 39);
  EXPECT_EQ(iv[1].last, 42);
  EXPECT_EQ(iv[1].reason, IntervalReason::kFarFromReference);
  // Padding never leaves the clip; a layout marker without a take column gets none.
  bad(0, 0) = 1;
  const auto iv2 = make_intervals(bad, reason, observed, {-1}, opt);
  EXPECT_TRUE(iv2.empty());
}

TEST(RepairOutliers, TheDisplacedMarkerOfARigidClusterIsRemovedAndOnlyIt) {
  // Four markers of a rigid body: every pair distance has a zero-width range.
  MarkerDistanceRanges r;
  r.num_markers = 4;
  const std::vector<Eigen::Vector3d> body = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.12, 0}, {0, 0, 0.08}};
  r.lo.assign(16, 0);
  r.hi.assign(16, 0);
  for (int a = 0; a < 4; ++a)
    for (int b = 0; b < 4; ++b) r.lo[a * 4 + b] = r.hi[a * 4 + b] = static_cast<float>((body[a] - body[b]).norm());
  std::vector<Eigen::Vector3d> obs = body;
  obs.insert(obs.end(), body.begin(), body.end());
  obs[4 + 2] += Eigen::Vector3d(0.2, 0.1, 0);  // frame 1, marker 2: a spike
  std::vector<std::uint8_t> valid(8, 1);
  EXPECT_EQ(remove_outlier_markers(r, obs, valid, 2), 1);
  EXPECT_EQ(valid, (std::vector<std::uint8_t>{1, 1, 1, 1, 1, 1, 0, 1}));
  // Within the margin (3 cm + 10 % of a zero range): kept.
  obs[4 + 2] = body[2] + Eigen::Vector3d(0.01, 0, 0);
  valid.assign(8, 1);
  EXPECT_EQ(remove_outlier_markers(r, obs, valid, 2), 0);
}

TEST(RepairSmoothing, QuadraticsPassUnchangedAndAnglesAreUnwrapped) {
  Motion m(50, 2, 0.01);
  for (int f = 0; f < 50; ++f) {
    m.at(f, 0) = 0.5 + 0.01 * f - 0.002 * f * f;  // a quadratic: SG of degree 2 keeps it
    double a = 3.0 + 0.02 * f;                     // an angle crossing +pi, stored wrapped
    m.at(f, 1) = a > std::numbers::pi ? a - 2 * std::numbers::pi : a;
  }
  Motion s = m;
  smooth_motion(s, {0, 1}, 7);
  for (int f = 0; f < 50; ++f) {
    EXPECT_NEAR(s.at(f, 0), m.at(f, 0), 1e-10);
    EXPECT_NEAR(s.at(f, 1), m.at(f, 1), 1e-10) << f;
  }
  EXPECT_THROW(smooth_motion(s, {0, 1}, 6), Error);
}

TEST(RepairSmoothing, TrajectorySmoothingKeepsSmoothMotionAndDampsJitter) {
  // One joint turning about z at 0.04 rad/frame (past pi, where the quaternion of a matrix changes sign) and moving on a parabola, plus alternating jitter.
  JointTrajectory clean(100, 1), noisy(100, 1);
  for (int f = 0; f < 100; ++f) {
    RigidTransform g;
    g.rotation = Eigen::AngleAxisd(0.04 * f, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    g.translation = Eigen::Vector3d(0.01 * f, 0.001 * f * f, 1.0);
    clean.set(f, 0, g);
    RigidTransform j = g;
    const double e = (f % 2 ? 1 : -1) * 0.01;
    j.rotation = g.rotation * Eigen::AngleAxisd(e, Eigen::Vector3d::UnitX()).toRotationMatrix();
    j.translation += Eigen::Vector3d(e, -e, e);
    noisy.set(f, 0, j);
  }
  auto angle = [](const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
    return Eigen::AngleAxisd(a * b.transpose()).angle();
  };
  JointTrajectory s = clean;
  smooth_trajectory(s, 7);
  double worst_rot = 0, worst_pos = 0;
  for (int f = 0; f < 100; ++f) {
    const RigidTransform a = s.at(f, 0), b = clean.at(f, 0);
    worst_rot = std::max(worst_rot, angle(a.rotation, b.rotation));
    worst_pos = std::max(worst_pos, (a.translation - b.translation).norm());
    EXPECT_NEAR((a.rotation.transpose() * a.rotation - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
  }
  // A steady turn is nearly a quadratic in quaternion space over 7 frames (measured 1.6e-5 rad); a sign
  // flip mishandled would show as an error near pi.
  EXPECT_LT(worst_rot, 1e-4);
  EXPECT_LT(worst_pos, 1e-12);  // a parabola exactly
  smooth_trajectory(noisy, 7);
  double noisy_err = 0;
  for (int f = 10; f < 90; ++f) noisy_err = std::max(noisy_err, angle(noisy.at(f, 0).rotation, clean.at(f, 0).rotation));
  EXPECT_LT(noisy_err, 0.01 * 0.3);  // alternating jitter mostly cancels
  EXPECT_THROW(smooth_trajectory(s, 4), Error);
}

// A synthetic take on the cmu41 template: every rotation channel swings sinusoidally (within its
// limits) while the root walks along x, markers by skinning, so the subject is exact.
struct SyntheticTake {
  Subject subject;
  MarkerTake clean;
  Motion motion;
};

SyntheticTake synthetic_take(int frames) {
  SyntheticTake s{load_template("cmu41"), {}, {}};
  const Skeleton& sk = s.subject.skeleton;
  Motion m(frames, sk.num_channels(), 1.0 / 120);
  for (int f = 0; f < frames; ++f) {
    const double t = f / 120.0;
    for (int c = 0; c < sk.num_channels(); ++c) {
      const Dof d = sk.channel_dof(c);
      double v = 0.0;
      if (sk.channel_joint(c) == 0) {
        v = is_rotation(d) ? (d == Dof::kRy ? 0.3 * std::sin(0.5 * t) : 0.0) : 0.0;
        if (d == Dof::kTx) v = 10.0 * t;  // skeleton units (CMU: ~5.6 cm each)
      } else if (is_rotation(d)) {
        v = 0.25 * std::sin(1.3 * t + 0.7 * c);
      }
      const ChannelLimit& l = sk.channel_limit(c);
      m.at(f, c) = std::clamp(v, l.lo, l.hi);
    }
  }
  s.clean = skin_markers(s.subject, m);
  s.clean.rate = 120.0;
  s.motion = m;
  return s;
}

// The synthetic take with the rotation channels of the foot (the child of LKNE's main joint, the shin)
// swinging at their own frequency (2.9 rad/s, against 1.3 for the others), and LKNE's true place moving
// with that joint's pose: in the shin's frame it sits 0.1 m times two entries of the ankle's local
// rotation off where the skinning puts it (skin sliding as the joint below turns; a 2-3 cm swing).
// `pose_truth` holds the moving markers, `clean` the skinned ones (the subject's own prediction).
struct PoseDependentTake {
  SyntheticTake s;
  MarkerTake pose_truth;
  int marker = -1, joint = -1;
  std::vector<Eigen::Matrix3d> joint_rotation;  // lab axes, the marker's main joint
};

PoseDependentTake pose_dependent_take(int frames) {
  PoseDependentTake p{synthetic_take(frames), {}, -1, -1, {}};
  SyntheticTake& s = p.s;
  const Skeleton& sk = s.subject.skeleton;
  p.joint = s.subject.layout.main_joints()[static_cast<std::size_t>(s.subject.layout.find("LKNE"))];
  const int child = sk.children(p.joint).front();
  for (int c = 0; c < sk.num_channels(); ++c)
    if (sk.channel_joint(c) == child && is_rotation(sk.channel_dof(c))) {
      const ChannelLimit& l = sk.channel_limit(c);
      for (int f = 0; f < frames; ++f) s.motion.at(f, c) = std::clamp(0.3 * std::sin(2.9 * f / 120.0 + c), l.lo, l.hi);
    }
  s.clean = skin_markers(s.subject, s.motion);
  s.clean.rate = 120.0;
  p.pose_truth = s.clean;
  p.marker = s.clean.find_marker("LKNE");
  const JointTrajectory t = joint_trajectory(sk, s.motion);
  for (int f = 0; f < frames; ++f) {
    const RigidTransform* g = t.whole_frame(f);
    const Eigen::Matrix3d below = g[p.joint].rotation.transpose() * g[child].rotation;
    p.joint_rotation.push_back(s.subject.lab.rotation * g[p.joint].rotation);
    p.pose_truth.position(f, p.marker) += p.joint_rotation.back() * Eigen::Vector3d(0.1 * below(0, 1), 0.1 * below(1, 2), 0.0);
  }
  return p;
}

TEST(RepairFill, APoseDependentOffsetIsLearnedWhereTheMarkerWasSeen) {
  // LKNE hidden for frames 400..519: the correction fitted on the other frames predicts it there to a
  // fraction of a millimetre (the offset is linear in the ankle's rotation entries), where the skinned
  // place is 1-3 cm off. With reach 0 (the shin's own rotation, which swings at another frequency) the
  // regression has nothing that follows the ankle: its validation in time (each half predicting the
  // other) finds it no better than a constant offset, and it is not used.
  PoseDependentTake p = pose_dependent_take(1200);
  const int n = p.s.clean.num_frames();
  MarkerTake input = p.pose_truth;
  std::vector<std::uint8_t> bad(static_cast<std::size_t>(n), 0);
  for (int f = 400; f < 520; ++f) input.set_valid(f, p.marker, false);
  bad[450] = 1;  // a marked frame (a spike, say) is not learned from either
  input.position(450, p.marker) += Eigen::Vector3d(0.5, 0, 0);
  const JointTrajectory reference = joint_trajectory(p.s.subject.skeleton, p.s.motion);
  auto worst_in_gap = [&](const std::vector<Eigen::Vector3d>& rebuilt) {
    double e = 0;
    for (int f = 400; f < 520; ++f) e = std::max(e, (rebuilt[f] - p.pose_truth.position(f, p.marker)).norm());
    return e;
  };
  std::vector<Eigen::Vector3d> skinned;
  for (int f = 0; f < n; ++f) skinned.push_back(p.s.clean.position(f, p.marker));
  std::vector<Eigen::Vector3d> reach2 = skinned, reach0 = skinned;
  ASSERT_TRUE(correct_rebuilt_by_pose(p.s.subject.skeleton, reference, p.joint, p.joint_rotation, input, p.marker, bad,
                                      1e-6, 2, reach2));
  EXPECT_FALSE(correct_rebuilt_by_pose(p.s.subject.skeleton, reference, p.joint, p.joint_rotation, input, p.marker, bad,
                                       1e-6, 0, reach0));
  EXPECT_EQ(reach0, skinned);
  std::printf("LKNE in its gap: skinned %.2f mm, corrected %.3f mm (reach 2), %.2f mm (reach 0)\n",
              1e3 * worst_in_gap(skinned), 1e3 * worst_in_gap(reach2), 1e3 * worst_in_gap(reach0));
  EXPECT_GT(worst_in_gap(skinned), 0.01);
  EXPECT_LT(worst_in_gap(reach2), 5e-4);
  EXPECT_GT(worst_in_gap(reach0), 0.5 * worst_in_gap(skinned));
  // A take long enough for the training frames to be thinned (4500 frames: every third seen one is
  // used) is learned as exactly.
  PoseDependentTake longer = pose_dependent_take(4500);
  MarkerTake longer_input = longer.pose_truth;
  for (int f = 400; f < 520; ++f) longer_input.set_valid(f, longer.marker, false);
  std::vector<Eigen::Vector3d> longer_rebuilt;
  for (int f = 0; f < longer_input.num_frames(); ++f) longer_rebuilt.push_back(longer.s.clean.position(f, longer.marker));
  ASSERT_TRUE(correct_rebuilt_by_pose(longer.s.subject.skeleton, joint_trajectory(longer.s.subject.skeleton, longer.s.motion),
                                      longer.joint, longer.joint_rotation, longer_input, longer.marker,
                                      std::vector<std::uint8_t>(static_cast<std::size_t>(longer_input.num_frames()), 0), 1e-6,
                                      2, longer_rebuilt));
  double longer_worst = 0;
  for (int f = 400; f < 520; ++f)
    longer_worst = std::max(longer_worst, (longer_rebuilt[f] - longer.pose_truth.position(f, longer.marker)).norm());
  EXPECT_LT(longer_worst, 5e-4);
  // Too few frames seen to learn from: nothing changes.
  MarkerTake hardly_seen = input;
  for (int f = 59; f < n; ++f) hardly_seen.set_valid(f, p.marker, false);
  std::vector<Eigen::Vector3d> untouched = skinned;
  EXPECT_FALSE(correct_rebuilt_by_pose(p.s.subject.skeleton, reference, p.joint, p.joint_rotation, hardly_seen, p.marker,
                                       bad, 1e-4, 2, untouched));
  EXPECT_EQ(untouched, skinned);
}

TEST(RepairFill, APoseDependentOffsetThatDoesNotHoldUpInTimeIsNotUsed) {
  // The marker seen in only 90 frames, its offset from the skinned place pure noise (1 cm, no pose in
  // it): with 28 features and a tiny ridge the regression fits the noise of those frames, and fitted on
  // either half it predicts the other half worse than a constant offset does, so it is refused. The
  // same frames with the true pose-dependent offset pass.
  PoseDependentTake p = pose_dependent_take(1200);
  const int n = p.s.clean.num_frames();
  const JointTrajectory reference = joint_trajectory(p.s.subject.skeleton, p.s.motion);
  const std::vector<std::uint8_t> bad(static_cast<std::size_t>(n), 0);
  std::vector<Eigen::Vector3d> skinned;
  for (int f = 0; f < n; ++f) skinned.push_back(p.s.clean.position(f, p.marker));
  MarkerTake noisy = p.s.clean, posed = p.pose_truth;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.01);
  for (int f = 0; f < n; ++f) {
    const bool seen = f >= 300 && f < 390;
    noisy.set_valid(f, p.marker, seen);
    posed.set_valid(f, p.marker, seen);
    if (seen) noisy.position(f, p.marker) += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  }
  std::vector<Eigen::Vector3d> from_noise = skinned, from_pose = skinned;
  EXPECT_FALSE(correct_rebuilt_by_pose(p.s.subject.skeleton, reference, p.joint, p.joint_rotation, noisy, p.marker, bad,
                                       1e-6, 2, from_noise));
  EXPECT_EQ(from_noise, skinned);
  EXPECT_TRUE(correct_rebuilt_by_pose(p.s.subject.skeleton, reference, p.joint, p.joint_rotation, posed, p.marker, bad,
                                      1e-6, 2, from_pose));
}

TEST(RepairTake, TheFillFollowsAPoseDependentOffsetOfTheMarker) {
  // The same take through the whole repair: LKNE lost for 1 s while the ankle swings. The fill meets the
  // real path at both borders either way; inside, the pose-dependent offset is followed only with
  // IntervalFillOptions::pose_offset_ridge on.
  PoseDependentTake p = pose_dependent_take(1200);
  MarkerTake broken = p.pose_truth;
  for (int f = 600; f < 720; ++f) broken.set_valid(f, p.marker, false);
  auto fill_error = [&](double ridge) {
    RepairOptions o;
    o.run.num_threads = 2;
    o.final_solve = false;
    o.fill.pose_offset_ridge = ridge;
    o.fill.limb_check_factor = 0;  // the checks' local fill places LKNE from the shank well either way
    const RepairResult r = repair_take(p.s.subject, broken, o);
    double e = 0;
    for (int f = 600; f < 720; ++f) e += (r.repaired.position(f, p.marker) - p.pose_truth.position(f, p.marker)).norm();
    return e / 120;
  };
  const double with = fill_error(IntervalFillOptions{}.pose_offset_ridge), without = fill_error(0);
  std::printf("LKNE's 1 s gap: %.2f mm with the pose-dependent offsets, %.2f mm without\n", 1e3 * with, 1e3 * without);
  EXPECT_GT(without, 0.005);
  EXPECT_LT(with, 0.25 * without);
}

// A reference that knows the true motion but holds the head turned a little off through frames
// [first, last] (a reference pulled by markers elsewhere: 0.06 rad at most, mid-way, none at the ends).
class HeadTurnedReference : public KinematicReference {
 public:
  HeadTurnedReference(const Motion& truth, int first, int last) : truth_(truth), first_(first), last_(last) {}
  std::string name() const override { return "head-turned"; }
  ReferenceSolve solve(const Subject& subject, const MarkerTake&, const MarkerMatch&, const Motion*,
                       const RunContext&) const override {
    ReferenceSolve out;
    out.globals = joint_trajectory(subject.skeleton, truth_);
    JointTrajectory& t = out.globals;
    const int head = subject.skeleton.find_joint("head");
    for (int f = first_; f <= last_; ++f) {
      const double angle = 0.06 * std::sin(std::numbers::pi * (f - first_) / (last_ - first_));
      Eigen::Matrix3d& r = t.whole_frame(f)[head].rotation;
      r = Eigen::AngleAxisd(angle, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix() * r;
    }
    return out;
  }

 private:
  Motion truth_;
  int first_, last_;
};

TEST(RepairTake, AnUnusedDuplicateColumnIsLeftAsItIs) {
  // The take holds RFHD twice (an export that repeats a set): the first column is a copy with fewer
  // samples, 1 m off, which must neither be used nor changed; the real RFHD, the last column, has
  // its gap filled as without the copy.
  SyntheticTake s = synthetic_take(240);
  const int n = s.clean.num_frames(), m = s.clean.num_markers();
  const int rfhd = s.clean.find_marker("RFHD");
  MarkerTake broken(n, m + 1);
  broken.labels = s.clean.labels;
  broken.labels.push_back("RFHD");
  broken.rate = s.clean.rate;
  for (int f = 0; f < n; ++f) {
    for (int c = 0; c < m; ++c)
      if (c != rfhd) broken.set(f, c, s.clean.position(f, c));
    if (f < 60) broken.set(f, rfhd, s.clean.position(f, rfhd) + Eigen::Vector3d(1.0, 0, 0));
    if (f < 100 || f >= 130) broken.set(f, m, s.clean.position(f, rfhd));
  }
  RepairOptions o;
  o.run.num_threads = 2;
  o.final_solve = false;
  const RepairResult r = repair_take(s.subject, broken, o);
  EXPECT_EQ(r.untouched_markers, 1);
  for (int f = 0; f < n; ++f) {
    ASSERT_EQ(r.repaired.valid(f, rfhd), f < 60) << f;
    if (f < 60) EXPECT_EQ(r.repaired.position(f, rfhd), broken.position(f, rfhd)) << f;
  }
  for (int f = 100; f < 130; ++f) {
    ASSERT_TRUE(r.repaired.valid(f, m)) << f;
    EXPECT_LT((r.repaired.position(f, m) - s.clean.position(f, rfhd)).norm(), 0.02) << f;
  }
}

TEST(RepairTake, AMarkerIsPlacedByTheOtherMarkersOfItsBodyWhereTheReferenceTurnedIt) {
  // RFHD lost for a second while the reference's head turns up to 0.06 rad off the true one. LFHD, LBHD
  // and RBHD stay in view: the rigid transform that maps their X̂ onto them undoes the turn, and the fill
  // is exact. Without that alignment the blend meets RFHD at both borders and misses it in between.
  SyntheticTake s = synthetic_take(600);
  MarkerTake broken = s.clean;
  const int rfhd = broken.find_marker("RFHD");
  for (int f = 240; f < 360; ++f) broken.set_valid(f, rfhd, false);
  const HeadTurnedReference reference(s.motion, 230, 370);
  auto fill_error = [&](int min_markers, double* worst) {
    RepairOptions o;
    o.run.num_threads = 2;
    o.final_solve = false;
    o.fill.body_fit_min_markers = min_markers;
    // The pose-dependent offsets off: their training frames beside the gap see the turned head too, and
    // the test is about the alignment alone; so is the limb check (its local fill places RFHD from the
    // other head markers exactly).
    o.fill.pose_offset_ridge = 0;
    o.fill.limb_check_factor = 0;
    const RepairResult r = repair_take(s.subject, broken, o, &reference);
    double sum = 0;
    *worst = 0;
    for (int f = 240; f < 360; ++f) {
      const double e = (r.repaired.position(f, rfhd) - s.clean.position(f, rfhd)).norm();
      sum += e;
      *worst = std::max(*worst, e);
    }
    return sum / 120;
  };
  double worst_with = 0, worst_without = 0;
  const double with = fill_error(IntervalFillOptions{}.body_fit_min_markers, &worst_with);
  const double without = fill_error(0, &worst_without);
  std::printf("RFHD's 1 s gap: %.3f mm with the own-body alignment, %.3f mm without\n", 1e3 * with, 1e3 * without);
  EXPECT_GT(without, 0.002);  // about 0.06 rad at ~0.1 m from the head joint, half of it on average
  EXPECT_LT(worst_with, 1e-6);
  // Two companions leave the roll about their axis open: no alignment from them.
  MarkerTake two_seen = broken;
  for (int f = 240; f < 360; ++f) two_seen.set_valid(f, two_seen.find_marker("LBHD"), false);
  RepairOptions o;
  o.final_solve = false;
  o.fill.pose_offset_ridge = 0;
  o.fill.limb_check_factor = 0;
  o.fill.distance_constraint_max_spread_m = 0;  // two steady neighbours fix a circle: the test is the alignment's
  const RepairResult r = repair_take(s.subject, two_seen, o, &reference);
  double sum = 0;
  for (int f = 240; f < 360; ++f) sum += (r.repaired.position(f, rfhd) - s.clean.position(f, rfhd)).norm();
  EXPECT_GT(sum / 120, 0.5 * without);
}

TEST(RepairFinalSolve, SolveTakeFromAGivenMotionStartsEachFrameThere) {
  SyntheticTake s = synthetic_take(100);
  SolveOptions o;
  o.num_threads = 2;
  // From the true motion, the markers are fitted at once: (almost) no iterations, zero residual.
  const SolveResult r = solve_take(s.subject, s.clean, o, &s.motion);
  EXPECT_LT(r.summary.marker_rms, 1e-9);
  EXPECT_LE(r.summary.mean_iterations, 2.0);
  for (auto fl : r.flags) EXPECT_EQ(fl & kFrameColdStart, 0);
  // Thread count does not matter.
  o.num_threads = 1;
  const SolveResult r1 = solve_take(s.subject, s.clean, o, &s.motion);
  EXPECT_EQ(r1.motion.values, r.motion.values);
  Motion wrong(99, s.subject.skeleton.num_channels(), 1.0 / 120);
  EXPECT_THROW(solve_take(s.subject, s.clean, o, &wrong), Error);
}

TEST(RepairTake, RepairsAGapASwapAndASpikeOfAnExactSubject) {
  SyntheticTake s = synthetic_take(600);
  MarkerTake broken = s.clean;
  const int knee = broken.find_marker("LKNE"), elb = broken.find_marker("LELB"), wra = broken.find_marker("LWRA"),
            toe = broken.find_marker("RTOE");
  ASSERT_GE(knee, 0);
  for (int f = 100; f <= 219; ++f) broken.set_valid(f, knee, false);  // 1 s gap
  for (int f = 300; f <= 339; ++f) std::swap(broken.position(f, elb), broken.position(f, wra));
  for (int f = 400; f <= 402; ++f) broken.position(f, toe) += Eigen::Vector3d(0.3, -0.2, 0.1);
  RepairOptions opt;
  opt.run.num_threads = 2;
  const RepairResult r = repair_take(s.subject, broken, opt);
  ASSERT_TRUE(r.final.has_value());
  double worst = 0;
  for (int f = 0; f < broken.num_frames(); ++f)
    for (int k = 0; k < broken.num_markers(); ++k) {
      ASSERT_TRUE(r.repaired.valid(f, k));
      worst = std::max(worst, (r.repaired.position(f, k) - s.clean.position(f, k)).norm());
    }
  // The subject is exact, so the robust solve rebuilds the markers to solver precision; the blend then
  // corrects what offset is left. 5 mm covers the solver's tolerance on this motion.
  EXPECT_LT(worst, 0.005);
  auto covered = [&](int marker, int f) {
    for (const auto& iv : r.intervals)
      if (iv.marker == marker && iv.first <= f && f <= iv.last) return &iv;
    return static_cast<const RepairInterval*>(nullptr);
  };
  ASSERT_NE(covered(knee, 150), nullptr);
  EXPECT_EQ(covered(knee, 150)->reason, IntervalReason::kMissing);
  ASSERT_NE(covered(elb, 320), nullptr);
  // The swapped samples sit on each other's rebuilt positions: given back (relabelled), not filled.
  EXPECT_EQ(covered(elb, 320)->reason, IntervalReason::kRelabelled);
  ASSERT_NE(covered(wra, 320), nullptr);
  ASSERT_NE(covered(toe, 401), nullptr);
  // Untouched samples are the input's, bit for bit.
  for (int f = 0; f < broken.num_frames(); ++f)
    for (int k = 0; k < broken.num_markers(); ++k)
      if (!r.changed[static_cast<std::size_t>(f) * broken.num_markers() + k] && broken.valid(f, k))
        ASSERT_EQ(r.repaired.position(f, k), broken.position(f, k));
  // The ordinary solve of the input was pulled by the swap; the final solve fits the repaired markers.
  EXPECT_GT(r.input_solve.max_frame_rms, 0.02);
  EXPECT_LT(r.final->summary.max_frame_rms, 0.005);
  // With a refinement pass of the reference (solved again without the bad samples): as exact.
  opt.refine_passes = 1;
  opt.final_solve = false;
  const RepairResult r2 = repair_take(s.subject, broken, opt);
  double worst2 = 0;
  for (int f = 0; f < broken.num_frames(); ++f)
    for (int k = 0; k < broken.num_markers(); ++k)
      worst2 = std::max(worst2, (r2.repaired.position(f, k) - s.clean.position(f, k)).norm());
  EXPECT_LT(worst2, 0.005);
  EXPECT_FALSE(r2.final.has_value());
}

TEST(RepairTake, ASwapOfTwoDistantMarkersIsGivenBackNotFilled) {
  // Head and toe markers trade labels for half a second: each observation sits exactly on the other
  // label's rebuilt position, so both are relabelled (exact), not filled from the reference.
  SyntheticTake s = synthetic_take(480);
  MarkerTake broken = s.clean;
  const int head = broken.find_marker("LFHD"), toe = broken.find_marker("RTOE");
  for (int f = 200; f < 260; ++f) std::swap(broken.position(f, head), broken.position(f, toe));
  RepairOptions opt;
  opt.run.num_threads = 2;
  opt.final_solve = false;
  const RepairResult r = repair_take(s.subject, broken, opt);
  bool relabelled = false;
  for (const auto& iv : r.intervals)
    if (iv.reason == IntervalReason::kRelabelled && (iv.marker == head || iv.marker == toe) && iv.first <= 230 &&
        230 <= iv.last) {
      relabelled = true;
      // Each half names the other label of the swap, whose input samples it holds.
      EXPECT_EQ(iv.partners, std::vector<int>{iv.marker == head ? toe : head}) << broken.labels[iv.marker];
    }
  EXPECT_TRUE(relabelled);
  for (const auto& iv : r.intervals)
    if (iv.reason != IntervalReason::kRelabelled) EXPECT_TRUE(iv.partners.empty());
  for (int f = 200; f < 260; ++f) {
    EXPECT_LT((r.repaired.position(f, head) - s.clean.position(f, head)).norm(), 1e-9);
    EXPECT_LT((r.repaired.position(f, toe) - s.clean.position(f, toe)).norm(), 1e-9);
  }
  // Without relabelling the same samples are filled from the reference: close, but not the input's.
  opt.detect.relabel_swaps = false;
  const RepairResult f = repair_take(s.subject, broken, opt);
  for (const auto& iv : f.intervals) EXPECT_NE(iv.reason, IntervalReason::kRelabelled);
}

TEST(RepairTake, GapsOnlyChangesNoObservedSampleAndMaxGapLeavesLongGaps) {
  // A swap, a spike and two gaps (20 and 150 frames): with gaps_only the swap and the spike stay as they
  // were, bit for bit, and both gaps are filled; with max_gap_frames 100 the long one stays missing.
  SyntheticTake s = synthetic_take(480);
  MarkerTake broken = s.clean;
  const int head = broken.find_marker("LFHD"), toe = broken.find_marker("RTOE"), knee = broken.find_marker("LKNE");
  const int wrist = broken.find_marker("RWRA");
  for (int f = 200; f < 260; ++f) std::swap(broken.position(f, head), broken.position(f, toe));
  broken.position(300, knee) += Eigen::Vector3d(0.3, 0, 0);
  for (int f = 100; f < 120; ++f) broken.set_valid(f, wrist, false);
  for (int f = 300; f < 450; ++f) broken.set_valid(f, head, false);
  RepairOptions opt;
  opt.run.num_threads = 2;
  opt.final_solve = false;
  opt.gaps_only = true;
  const RepairResult r = repair_take(s.subject, broken, opt);
  for (int f = 0; f < broken.num_frames(); ++f)
    for (int c = 0; c < broken.num_markers(); ++c) {
      if (broken.valid(f, c)) {
        ASSERT_TRUE(r.repaired.valid(f, c));
        ASSERT_EQ(r.repaired.position(f, c), broken.position(f, c)) << broken.labels[c] << " frame " << f;
      } else {
        EXPECT_TRUE(r.repaired.valid(f, c)) << broken.labels[c] << " frame " << f;
      }
    }
  for (const auto& iv : r.intervals) {
    EXPECT_EQ(iv.reason, IntervalReason::kMissing);
    EXPECT_EQ(iv.frames_missing, iv.last - iv.first + 1);
  }
  EXPECT_LT((r.repaired.position(110, wrist) - s.clean.position(110, wrist)).norm(), 0.02);
  opt.max_gap_frames = 100;
  const RepairResult left = repair_take(s.subject, broken, opt);
  ASSERT_EQ(left.left_gaps.size(), 1u);
  EXPECT_EQ(left.left_gaps[0].marker, head);
  EXPECT_EQ(left.left_gaps[0].frames_missing, 150);
  for (int f = 300; f < 450; ++f) EXPECT_FALSE(left.repaired.valid(f, head));
  EXPECT_TRUE(left.repaired.valid(110, wrist));
  // In seconds at the take's 120 Hz: 1 s = 120 frames, the same.
  opt.max_gap_frames = 0;
  opt.max_gap_s = 1.0;
  EXPECT_EQ(repair_take(s.subject, broken, opt).left_gaps.size(), 1u);
  // Without gaps_only the swap is given back and the spike filled.
  opt.gaps_only = false;
  opt.max_gap_s = 0;
  const RepairResult full = repair_take(s.subject, broken, opt);
  EXPECT_LT((full.repaired.position(230, head) - s.clean.position(230, head)).norm(), 1e-9);
  EXPECT_LT((full.repaired.position(300, knee) - s.clean.position(300, knee)).norm(), 0.02);
}

TEST(RepairTake, ExcludedMarkersAndThoseOutsideOnlyMarkersStayAsTheyWere) {
  // The swapped head/toe pair and a gap of the wrist: excluding LFHD keeps its swapped samples and
  // nothing else of it changes; RTOE, its partner, is still given back; --markers RWRA repairs the wrist alone.
  SyntheticTake s = synthetic_take(480);
  MarkerTake broken = s.clean;
  const int head = broken.find_marker("LFHD"), toe = broken.find_marker("RTOE"), wrist = broken.find_marker("RWRA");
  for (int f = 200; f < 260; ++f) std::swap(broken.position(f, head), broken.position(f, toe));
  for (int f = 100; f < 120; ++f) broken.set_valid(f, wrist, false);
  RepairOptions opt;
  opt.run.num_threads = 2;
  opt.final_solve = false;
  opt.exclude_markers = {"LFHD"};
  const RepairResult r = repair_take(s.subject, broken, opt);
  EXPECT_EQ(r.kept_markers, 1);
  for (int f = 0; f < broken.num_frames(); ++f) ASSERT_EQ(r.repaired.position(f, head), broken.position(f, head));
  for (const auto& iv : r.intervals) EXPECT_NE(iv.marker, head);
  EXPECT_LT((r.repaired.position(230, toe) - s.clean.position(230, toe)).norm(), 0.02);
  EXPECT_TRUE(r.repaired.valid(110, wrist));
  opt.exclude_markers.clear();
  opt.only_markers = {"RWRA"};
  const RepairResult w = repair_take(s.subject, broken, opt);
  EXPECT_EQ(w.kept_markers, broken.num_markers() - 1);
  for (const auto& iv : w.intervals) EXPECT_EQ(iv.marker, wrist);
  EXPECT_TRUE(w.repaired.valid(110, wrist));
  for (int f = 200; f < 260; ++f) ASSERT_EQ(w.repaired.position(f, toe), broken.position(f, toe));
  opt.only_markers = {"NOSUCH"};
  EXPECT_THROW(repair_take(s.subject, broken, opt), Error);
}

TEST(RepairEvidence, GoodSamplesTheModelDisagreesWithStayAsTheyWere) {
  // The take is right and a solve of it is wrong: a user solve Y with the left leg bent 0.6 rad off for
  // 40 frames. Algorithm 1 then marks the leg's markers there (joint disagreement), but nothing in the
  // take shows them wrong (their distances on the bone hold, no jump), so the evidence rule keeps them bit
  // for bit; without it they are replaced. A spike on the same take is still repaired, with its evidence.
  SyntheticTake s = synthetic_take(480);
  MarkerTake broken = s.clean;
  const int toe = broken.find_marker("RTOE");
  for (int f = 400; f <= 402; ++f) broken.position(f, toe) += Eigen::Vector3d(0.3, -0.2, 0.1);
  Motion wrong = s.motion;
  const Skeleton& sk = s.subject.skeleton;
  const int femur = sk.find_joint("lfemur");
  ASSERT_GE(femur, 0);
  for (int f = 200; f < 240; ++f) wrong.at(f, sk.joint(femur).first_channel) += 0.6;
  const std::vector<int> leg = {broken.find_marker("LKNE"), broken.find_marker("LSHN"), broken.find_marker("LANK"),
                                broken.find_marker("LHEE"), broken.find_marker("LTOE")};
  RepairOptions opt;
  opt.run.num_threads = 2;
  opt.final_solve = false;
  const RepairResult with = repair_take(s.subject, broken, opt, nullptr, &wrong);
  for (int f = 200; f < 240; ++f)
    for (int k : leg) {
      ASSERT_GE(k, 0);
      ASSERT_EQ(with.repaired.position(f, k), broken.position(f, k)) << "frame " << f << " marker " << broken.labels[k];
    }
  const RepairInterval* spike = nullptr;
  for (const auto& iv : with.intervals) {
    EXPECT_NE(iv.reason, IntervalReason::kJointDisagreement);
    // Every interval that changed a seen sample says why, with evidence of the take's own.
    if (iv.frames_missing < iv.last - iv.first + 1)
      EXPECT_NE(iv.evidence & (kEvidenceJump | kEvidenceRigidDistance | kEvidenceSwap | kEvidenceFarFromModel), 0u)
          << broken.labels[iv.marker] << " " << iv.first << "-" << iv.last;
    if (iv.marker == toe && iv.first <= 401 && 401 <= iv.last) spike = &iv;
  }
  ASSERT_NE(spike, nullptr);
  EXPECT_TRUE(spike->evidence & kEvidenceJump);
  EXPECT_TRUE(spike->evidence & kEvidenceRigidDistance);
  EXPECT_GT(spike->confidence, 0.8);
  EXPECT_LT((with.repaired.position(401, toe) - s.clean.position(401, toe)).norm(), 0.005);

  opt.evidence.enabled = false;  // the paper's rule: every marked sample is replaced
  const RepairResult without = repair_take(s.subject, broken, opt, nullptr, &wrong);
  int replaced = 0;
  for (const auto& iv : without.intervals)
    if (iv.reason == IntervalReason::kJointDisagreement && iv.first < 240 && iv.last >= 200) ++replaced;
  EXPECT_GE(replaced, 3);
}

TEST(RepairEvidence, AShiftedMarkerIsFoundByItsBrokenDistancesAndGapsByBeingMissing) {
  // A marker reconstructed 12 cm off its place for 50 frames: its distances to the markers on its bone
  // break (rigid-distance) and its path steps off and back (jump), so it is replaced over exactly
  // those frames; a gap is always filled (missing), and its confidence falls with its length.
  SyntheticTake s = synthetic_take(480);
  MarkerTake broken = s.clean;
  const int head = broken.find_marker("RFHD"), knee = broken.find_marker("RKNE"), wrist = broken.find_marker("LWRB");
  for (int f = 100; f < 150; ++f) broken.position(f, head) += Eigen::Vector3d(0.08, 0.08, 0.04);
  for (int f = 200; f < 215; ++f) broken.set_valid(f, knee, false);
  for (int f = 250; f < 400; ++f) broken.set_valid(f, wrist, false);
  // Two gaps three good frames apart: one interval, whose three seen frames are written back as they were.
  const int ankle = broken.find_marker("LANK");
  for (int f = 300; f < 320; ++f)
    if (f < 310 || f > 312) broken.set_valid(f, ankle, false);
  RepairOptions opt;
  opt.run.num_threads = 2;
  opt.final_solve = false;
  const RepairResult r = repair_take(s.subject, broken, opt);
  auto covering = [&](int marker, int f) {
    for (const auto& iv : r.intervals)
      if (iv.marker == marker && iv.first <= f && f <= iv.last) return &iv;
    return static_cast<const RepairInterval*>(nullptr);
  };
  const RepairInterval* shift = covering(head, 125);
  ASSERT_NE(shift, nullptr);
  // The step off the path and the step back bracket exactly the shifted frames.
  EXPECT_EQ(shift->first, 100);
  EXPECT_EQ(shift->last, 149);
  EXPECT_TRUE(shift->evidence & kEvidenceJump);
  EXPECT_TRUE(shift->evidence & kEvidenceRigidDistance);
  EXPECT_FALSE(shift->evidence & kEvidenceMissing);
  const std::vector<std::string> names = evidence_names(shift->evidence);
  EXPECT_NE(std::find(names.begin(), names.end(), "rigid-distance"), names.end());
  for (int f = 100; f < 150; ++f) EXPECT_LT((r.repaired.position(f, head) - s.clean.position(f, head)).norm(), 0.005);
  const RepairInterval* short_gap = covering(knee, 205);
  const RepairInterval* long_gap = covering(wrist, 300);
  ASSERT_NE(short_gap, nullptr);
  ASSERT_NE(long_gap, nullptr);
  EXPECT_EQ(short_gap->evidence, kEvidenceMissing);
  EXPECT_EQ(evidence_names(long_gap->evidence), std::vector<std::string>{"missing"});
  EXPECT_GT(short_gap->confidence, long_gap->confidence);
  const RepairInterval* merged = covering(ankle, 305);
  ASSERT_NE(merged, nullptr);
  EXPECT_EQ(merged->first, 300);
  EXPECT_EQ(merged->last, 319);
  const auto m = static_cast<std::size_t>(broken.num_markers());
  for (int f = 310; f <= 312; ++f) {
    EXPECT_EQ(r.repaired.position(f, ankle), broken.position(f, ankle));
    EXPECT_EQ(r.changed[static_cast<std::size_t>(f) * m + ankle], 0);
  }
  EXPECT_EQ(r.changed[static_cast<std::size_t>(305) * m + ankle], 1);
  EXPECT_GT(long_gap->confidence, 0.0);
  EXPECT_LE(short_gap->confidence, 1.0);
}

// Four markers of one rigid body turning and moving: marker 0 missing over frames [100, 199], filled
// `error` off the truth; the others seen throughout, on another joint than marker 0.
struct RigidBodyFill {
  MarkerTake unmarked, out;
  std::vector<Eigen::Vector3d> truth;
  std::vector<RepairInterval> intervals;
  std::vector<int> columns{0, 1, 2, 3}, joints{1, 2, 2, 2};
};

RigidBodyFill rigid_body_fill(const std::function<Eigen::Vector3d(int)>& error) {
  RigidBodyFill r;
  const int n = 300;
  r.unmarked.resize(n, 4);
  r.unmarked.labels = {"A", "B", "C", "D"};
  r.unmarked.rate = 100.0;
  const Eigen::Vector3d body[4] = {{0.1, 0.02, 0.0}, {-0.05, 0.08, 0.01}, {0.0, -0.07, 0.03}, {0.02, 0.01, 0.12}};
  for (int f = 0; f < n; ++f) {
    const double t = f / 100.0;
    const Eigen::Matrix3d rot = (Eigen::AngleAxisd(0.8 * std::sin(t), Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(0.3 * t, Eigen::Vector3d::UnitX())).toRotationMatrix();
    const Eigen::Vector3d at(0.5 * t, 0.2 * std::cos(t), 1.0);
    for (int k = 0; k < 4; ++k) r.unmarked.set(f, k, at + rot * body[k]);
    r.truth.push_back(r.unmarked.position(f, 0));
  }
  r.out = r.unmarked;
  for (int f = 100; f <= 199; ++f) {
    r.unmarked.set_valid(f, 0, false);
    r.out.set(f, 0, r.truth[f] + error(f));
  }
  RepairInterval iv;
  iv.marker = 0, iv.first = 100, iv.last = 199, iv.fill = blend_name(BlendKind::kCubic);
  r.intervals = {iv};
  return r;
}

double mean_error(const RigidBodyFill& r) {
  double e = 0;
  for (int f = 100; f <= 199; ++f) e += (r.out.position(f, 0) - r.truth[f]).norm();
  return e / 100;
}

TEST(RepairFill, TheDistanceConstraintPullsAFillBackToItsRigidNeighbours) {
  // A bump of up to 3 cm in the middle of the fill, where the fill is least sure of itself.
  const auto bump = [](int f) -> Eigen::Vector3d {
    return Eigen::Vector3d(0.03, -0.01, 0.01) * std::sin((f - 99) * std::numbers::pi / 101);
  };
  const IntervalFillOptions o;
  RigidBodyFill r = rigid_body_fill(bump);
  const double before = mean_error(r);
  EXPECT_GT(before, 0.015);
  constrain_fills_to_neighbour_distances(r.unmarked, r.columns, r.joints, r.intervals, o, 1, r.out);
  // Three neighbours at fixed distances place the marker; the pull of the fill (sigma 8 mm mid-interval
  // against their 3 mm floor, along the directions they fix least) leaves some of the error.
  EXPECT_LT(mean_error(r), 0.4 * before);
  for (int f = 0; f < 300; ++f)
    if (f < 100 || f > 199) EXPECT_EQ(r.out.position(f, 0), r.truth[f]) << f;  // seen samples untouched

  // A fill that keeps every distance stays where it is.
  RigidBodyFill exact = rigid_body_fill([](int) { return Eigen::Vector3d::Zero(); });
  constrain_fills_to_neighbour_distances(exact.unmarked, exact.columns, exact.joints, exact.intervals, o, 1, exact.out);
  EXPECT_LT(mean_error(exact), 1e-9);

  // One neighbour fixes only the distance to it: an error across that direction stays.
  RigidBodyFill one = rigid_body_fill(bump);
  one.columns = {0, 1};
  constrain_fills_to_neighbour_distances(one.unmarked, one.columns, one.joints, one.intervals, o, 1, one.out);
  const double after_one = mean_error(one);
  EXPECT_LT(after_one, before);
  EXPECT_GT(after_one, 0.3 * before);

  // Left as they are: off; a fill the checks chose (rigid, PCA, ...); frames where the own-body
  // alignment's markers (three on the marker's joint) were in view.
  auto unchanged = [&](const std::function<void(RigidBodyFill&, IntervalFillOptions&)>& setup) {
    RigidBodyFill t = rigid_body_fill(bump);
    IntervalFillOptions to;
    setup(t, to);
    constrain_fills_to_neighbour_distances(t.unmarked, t.columns, t.joints, t.intervals, to, 1, t.out);
    return std::abs(mean_error(t) - before) < 1e-12;
  };
  EXPECT_TRUE(unchanged([](RigidBodyFill&, IntervalFillOptions& to) { to.distance_constraint_max_spread_m = 0; }));
  EXPECT_TRUE(unchanged([](RigidBodyFill& t, IntervalFillOptions&) { t.intervals[0].fill = "rigid"; }));
  EXPECT_TRUE(unchanged([](RigidBodyFill& t, IntervalFillOptions&) { t.joints = {2, 2, 2, 2}; }));
  EXPECT_FALSE(unchanged([](RigidBodyFill& t, IntervalFillOptions& to) {
    t.joints = {2, 2, 2, 2};
    to.body_fit_min_markers = 4;
  }));
}

TEST(RepairTake, ClearErrorsForTakesItCannotWorkOn) {
  SyntheticTake s = synthetic_take(20);
  MarkerTake other(20, 2);
  other.labels = {"FOO", "BAR"};
  other.rate = 120;
  try {
    repair_take(s.subject, other);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("none of the subject's 41 markers"), std::string::npos) << e.what();
  }
  auto expect_refused = [&](auto spoil) {
    RepairOptions bad;
    spoil(bad.fill);
    EXPECT_THROW(repair_take(s.subject, s.clean, bad), Error);
  };
  expect_refused([](IntervalFillOptions& f) { f.padding_frames = -1; });
  expect_refused([](IntervalFillOptions& f) { f.donor_check_max_deviation_m = std::nan(""); });
  expect_refused([](IntervalFillOptions& f) { f.donor_check_max_spread_m = -0.01; });
  expect_refused([](IntervalFillOptions& f) { f.donor_check_min_validation_frames = -1; });
  expect_refused([](IntervalFillOptions& f) { f.limb_check_pca_factor = -1; });
  expect_refused([](IntervalFillOptions& f) { f.limb_check_min_validation_frames = -1; });
  expect_refused([](IntervalFillOptions& f) { f.pose_offset_ridge = -1; });
  expect_refused([](IntervalFillOptions& f) { f.pose_offset_reach = -1; });
  expect_refused([](IntervalFillOptions& f) { f.body_fit_min_markers = -1; });
  expect_refused([](IntervalFillOptions& f) { f.body_fit_max_residual_m = -1e-3; });
  expect_refused([](IntervalFillOptions& f) { f.donor_check_short_span_max_distance_m = -0.1; });
  expect_refused([](IntervalFillOptions& f) { f.distance_constraint_max_spread_m = -0.01; });
  expect_refused([](IntervalFillOptions& f) { f.distance_constraint_fill_sigma_m = 0; });
  expect_refused([](IntervalFillOptions& f) { f.distance_constraint_neighbours = 0; });
  for (auto spoil : {+[](RepairOptions& o) { o.refill_passes = -1; }, +[](RepairOptions& o) { o.refill_min_frames = -1; },
                     +[](RepairOptions& o) { o.refill_tolerance = -1e-4; }, +[](RepairOptions& o) { o.refine_passes = -1; }}) {
    RepairOptions bad;
    spoil(bad);
    EXPECT_THROW(repair_take(s.subject, s.clean, bad), Error);
  }
  Motion wrong(5, s.subject.skeleton.num_channels(), 1.0 / 120);
  EXPECT_THROW(repair_take(s.subject, s.clean, {}, nullptr, &wrong), Error);
}

TEST(RepairTake, AllMarkersMissingForASecondIsBridgedAndFilled) {
  SyntheticTake s = synthetic_take(480);
  MarkerTake broken = s.clean;
  for (int f = 200; f < 320; ++f)
    for (int k = 0; k < broken.num_markers(); ++k) broken.set_valid(f, k, false);
  RepairOptions opt;
  opt.run.num_threads = 1;
  const RepairResult r = repair_take(s.subject, broken, opt);
  for (int f = 200; f < 320; ++f)
    for (int k = 0; k < broken.num_markers(); ++k) ASSERT_TRUE(r.repaired.valid(f, k));
  EXPECT_GT(r.input_solve.bridged_frames, 100);
}

TEST(RepairReference, UnobservedLimbsAreInterpolatedBetweenTheirObservedPoses) {
  // The left leg's markers unused for 40 frames and the leg's pose there replaced by nonsense (as a solve
  // holding it does): the interpolation brings back a pose near the true one; nothing else changes.
  SyntheticTake s = synthetic_take(240);
  const Skeleton& sk = s.subject.skeleton;
  const JointTrajectory truth = joint_trajectory(sk, s.motion);
  const int femur = sk.find_joint("lfemur");
  ASSERT_GE(femur, 0);
  std::vector<std::uint8_t> below(static_cast<std::size_t>(sk.num_joints()), 0);
  below[femur] = 1;
  for (int i = femur + 1; i < sk.num_joints(); ++i) below[i] = sk.joint(i).parent >= 0 && below[sk.joint(i).parent];
  const int m = s.subject.layout.num_markers();
  std::vector<std::uint8_t> used(static_cast<std::size_t>(240) * m, 1);
  int leg_markers = 0;
  for (int k = 0; k < m; ++k) {
    bool on_leg = false;
    for (const auto& a : s.subject.layout.markers[k].attachments) on_leg = on_leg || below[a.joint];
    if (!on_leg) continue;
    ++leg_markers;
    for (int f = 100; f < 140; ++f) used[static_cast<std::size_t>(f) * m + k] = 0;
  }
  ASSERT_GE(leg_markers, 5);
  JointTrajectory t = truth;
  const Eigen::Matrix3d twist = Eigen::AngleAxisd(0.8, Eigen::Vector3d::UnitX()).toRotationMatrix();
  for (int f = 100; f < 140; ++f) {
    RigidTransform* g = t.whole_frame(f);
    const RigidTransform hip = g[femur];
    for (int i = 0; i < sk.num_joints(); ++i) {
      if (!below[i]) continue;  // the leg turned about the hip
      g[i].rotation = twist * g[i].rotation;
      g[i].translation = hip.translation + twist * (g[i].translation - hip.translation);
    }
  }
  const long changed = interpolate_unobserved_joints(s.subject, used, t);
  // Changed: the joints every marker of whose subtree is a leg marker (the leg, and a marker-less joint
  // above it such as lhipjoint), 40 frames each; joints never observed (no marker below them) are left.
  std::vector<std::uint8_t> has_other(static_cast<std::size_t>(sk.num_joints()), 0);
  for (int k = 0; k < m; ++k) {
    if (!used[static_cast<std::size_t>(120) * m + k]) continue;
    for (const auto& a : s.subject.layout.markers[k].attachments)
      for (int i = a.joint; i >= 0; i = sk.joint(i).parent) has_other[i] = 1;
  }
  std::vector<std::uint8_t> has_any(static_cast<std::size_t>(sk.num_joints()), 0);  // else never observed: left
  for (const auto& mk : s.subject.layout.markers)
    for (const auto& a : mk.attachments)
      for (int i = a.joint; i >= 0; i = sk.joint(i).parent) has_any[i] = 1;
  long expected = 0;
  for (int i = 0; i < sk.num_joints(); ++i) expected += has_any[i] && !has_other[i] ? 40 : 0;
  int leg_joints = 0;
  for (auto b : below) leg_joints += b;
  EXPECT_GE(expected, 40L * leg_joints);
  EXPECT_EQ(changed, expected);
  double worst_pos = 0, worst_rot = 0;
  for (int f = 0; f < 240; ++f)
    for (int i = 0; i < sk.num_joints(); ++i) {
      const RigidTransform a = t.at(f, i);
      const RigidTransform b = truth.at(f, i);
      if (f < 100 || f >= 140 || !below[i]) {
        ASSERT_LT((a.translation - b.translation).norm(), 1e-9) << f << " " << i;
        ASSERT_LT((a.rotation - b.rotation).norm(), 1e-9) << f << " " << i;
        continue;
      }
      worst_pos = std::max(worst_pos, (a.translation - b.translation).norm() * s.subject.lab.scale);
      worst_rot = std::max(worst_rot, Eigen::AngleAxisd(a.rotation * b.rotation.transpose()).angle());
    }
  // Channels swing at 1.3 rad/s: over 1/3 s a chord of the sine is within a few hundredths of a radian.
  EXPECT_LT(worst_rot, 0.08);
  EXPECT_LT(worst_pos, 0.03);  // metres
  EXPECT_GT(worst_rot, 0.0);
}

// Both forms of a trajectory give the same transforms after the smoother, bit for bit; a transform set
// whole into a compact one reads back as set; the compact form is smaller.
TEST(JointTrajectoryForms, CompactReadsBackTheSameBitsAsWhole) {
  const int n = 60, nj = 3;
  JointTrajectory whole(n, nj), compact(n, nj, true);
  EXPECT_TRUE(compact.compact());
  EXPECT_FALSE(whole.compact());
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.02);
  for (int f = 0; f < n; ++f)
    for (int j = 0; j < nj; ++j) {
      RigidTransform g;  // a matrix not made from a quaternion: FK's products of axis rotations
      g.rotation = Eigen::AngleAxisd(0.05 * f + noise(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                   Eigen::AngleAxisd(0.3 * j + noise(rng), Eigen::Vector3d::UnitX()).toRotationMatrix();
      g.translation = Eigen::Vector3d(0.01 * f, j + noise(rng), 1.0);
      whole.set(f, j, g);
      compact.set(f, j, Eigen::Quaterniond(g.rotation), g.translation);
    }
  smooth_trajectory(whole, 7);
  smooth_trajectory(compact, 7);
  for (int f = 0; f < n; ++f)
    for (int j = 0; j < nj; ++j) {
      const RigidTransform a = whole.at(f, j), b = compact.at(f, j);
      ASSERT_TRUE(a.rotation == b.rotation && a.translation == b.translation) << f << " " << j;
    }
  // A transform set whole stays exact, and a quaternion set over it again is held as one.
  RigidTransform odd;
  odd.rotation = Eigen::AngleAxisd(1.0, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  odd.translation = Eigen::Vector3d(1, 2, 3);
  compact.set(5, 1, odd);
  EXPECT_TRUE(compact.at(5, 1).rotation == odd.rotation);
  EXPECT_TRUE(compact.translation(5, 1) == odd.translation);
  EXPECT_TRUE(compact.at(5, 0).rotation == whole.at(5, 0).rotation);  // the frame's other joints as they were
  JointTrajectory copy(n, nj, true);
  copy.copy_from(5, 1, compact, 5);
  copy.copy_from(6, 1, compact, 6);
  EXPECT_TRUE(copy.at(5, 1).rotation == odd.rotation);
  EXPECT_TRUE(copy.at(6, 1).rotation == whole.at(6, 1).rotation);
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()));
  compact.set(5, 1, q, Eigen::Vector3d::Zero());
  EXPECT_TRUE(compact.at(5, 1).rotation == q.toRotationMatrix());
  EXPECT_THROW(compact.whole_frame(0), Error);
  EXPECT_LT(static_cast<double>(compact.bytes()), 0.6 * static_cast<double>(whole.bytes()));
}

// reference_trajectory (FK, interpolation and smoothing frame by frame, held compact) gives the
// transforms of the three steps on a whole trajectory, bit for bit.
TEST(RepairReference, ReferenceTrajectoryIsTheThreeStepsBitForBit) {
  SyntheticTake s = synthetic_take(240);
  const Skeleton& sk = s.subject.skeleton;
  const int m = s.subject.layout.num_markers();
  const int femur = sk.find_joint("lfemur");
  ASSERT_GE(femur, 0);
  std::vector<std::uint8_t> used(static_cast<std::size_t>(240) * m, 1);
  for (int k = 0; k < m; ++k)
    for (const auto& a : s.subject.layout.markers[k].attachments)
      if (a.joint >= femur && a.joint <= femur + 3)
        for (int f = 100; f < 140; ++f) used[static_cast<std::size_t>(f) * m + k] = 0;
  for (const int window : {1, 7}) {
    JointTrajectory steps = joint_trajectory(sk, s.motion);
    const long changed = interpolate_unobserved_joints(s.subject, used, steps);
    EXPECT_GT(changed, 0);
    smooth_trajectory(steps, window);
    const JointTrajectory built = reference_trajectory(s.subject, s.motion, &used, window);
    EXPECT_EQ(built.compact(), window > 1);
    for (int f = 0; f < 240; ++f)
      for (int i = 0; i < sk.num_joints(); ++i) {
        const RigidTransform a = steps.at(f, i), b = built.at(f, i);
        ASSERT_TRUE(a.rotation == b.rotation && a.translation == b.translation) << window << " " << f << " " << i;
      }
  }
}

TEST(RepairReference, PartlyObservedLimbJointsGetInterpolatedPriorChannels) {
  // One wrist marker unused for 40 frames: every limb joint with that marker on it or below it (and at
  // most max_markers markers there) gets its rotation channels there interpolated linearly between
  // frames 99 and 140; every other value stays. A marker unused all through counts for nothing.
  SyntheticTake s = synthetic_take(240);
  const Skeleton& sk = s.subject.skeleton;
  const int m = s.subject.layout.num_markers();
  const int wrist = s.subject.layout.find("LWRB");
  const int never = s.subject.layout.find("RFIN");
  ASSERT_GE(wrist, 0);
  ASSERT_GE(never, 0);
  std::vector<std::uint8_t> used(static_cast<std::size_t>(240) * m, 1);
  for (int f = 100; f < 140; ++f) used[static_cast<std::size_t>(f) * m + wrist] = 0;
  for (int f = 0; f < 240; ++f) used[static_cast<std::size_t>(f) * m + never] = 0;
  // Markers on each joint or below it, worked out here from the attachments.
  std::vector<int> count(static_cast<std::size_t>(sk.num_joints()), 0);
  std::vector<std::uint8_t> has_wrist(static_cast<std::size_t>(sk.num_joints()), 0);
  for (int k = 0; k < m; ++k) {
    std::vector<std::uint8_t> on(static_cast<std::size_t>(sk.num_joints()), 0);
    for (const auto& a : s.subject.layout.markers[k].attachments)
      for (int i = a.joint; i >= 0; i = sk.joint(i).parent) on[i] = 1;
    for (int i = 0; i < sk.num_joints(); ++i) {
      count[i] += on[i];
      if (k == wrist && on[i]) has_wrist[i] = 1;
    }
  }
  const int max_markers = 8;
  Motion prior = s.motion;
  const long changed = partly_observed_prior(s.subject, used, max_markers, prior);
  long expected = 0;
  int limb_joints = 0;
  for (int i = 1; i < sk.num_joints(); ++i) {
    const Joint& joint = sk.joint(i);
    const bool limb = has_wrist[i] && count[i] <= max_markers && joint.num_channels() > 0;
    limb_joints += limb;
    expected += limb ? 40 : 0;
    for (int ci = 0; ci < joint.num_channels(); ++ci) {
      const int c = joint.first_channel + ci;
      for (int f = 0; f < 240; ++f) {
        double want = s.motion.at(f, c);
        if (limb && !is_translation(joint.channels[ci]) && f >= 100 && f < 140) {
          const double u = (f - 99) / 41.0;
          want = (1 - u) * s.motion.at(99, c) + u * s.motion.at(140, c);
        }
        ASSERT_NEAR(prior.at(f, c), want, 1e-12) << joint.name << " channel " << ci << " frame " << f;
      }
    }
  }
  EXPECT_GE(limb_joints, 2);  // the wrist and the joints above it up to the arm
  EXPECT_EQ(changed, expected);
  Motion untouched = s.motion;
  EXPECT_EQ(partly_observed_prior(s.subject, used, 0, untouched), 0);
  EXPECT_EQ(untouched.values, s.motion.values);
  std::vector<std::uint8_t> short_mask(used.begin(), used.end() - m);
  EXPECT_THROW(partly_observed_prior(s.subject, short_mask, max_markers, untouched), Error);
}

TEST(RepairReference, TrunkJointsWithTooFewOwnMarkersGetInterpolatedPriorChannels) {
  // The root's own markers (three pelvis markers in cmu41) all gone in frames 100..139, all but two in
  // 160..179. With trunk_min_markers 2 only the first run leaves the root with fewer than 2: there its
  // rotation and translation channels are interpolated between frames 99 and 140; the second run keeps
  // the solve's values.
  SyntheticTake s = synthetic_take(240);
  const Skeleton& sk = s.subject.skeleton;
  const int m = s.subject.layout.num_markers();
  std::vector<int> pelvis;
  const std::vector<int> main_joint = s.subject.layout.main_joints();
  for (int k = 0; k < m; ++k)
    if (main_joint[k] == 0) pelvis.push_back(k);
  ASSERT_GE(pelvis.size(), 3u);
  std::vector<std::uint8_t> used(static_cast<std::size_t>(240) * m, 1);
  for (int f = 100; f < 140; ++f)
    for (int k : pelvis) used[static_cast<std::size_t>(f) * m + k] = 0;
  for (int f = 160; f < 180; ++f)
    for (std::size_t i = 2; i < pelvis.size(); ++i) used[static_cast<std::size_t>(f) * m + pelvis[i]] = 0;
  // Pelvis markers blended onto the thighs also make the legs partly observed (the limb rule, tested
  // above): compare with the prior without the trunk rule, which differs by the root's channels alone.
  Motion limbs_only = s.motion, prior = s.motion;
  const long limb_changes = partly_observed_prior(s.subject, used, 8, limbs_only, 0);
  const long changed = partly_observed_prior(s.subject, used, 8, prior, 2);
  EXPECT_EQ(changed - limb_changes, 40);
  const Joint& root = sk.joint(0);
  ASSERT_EQ(root.num_channels(), 6);  // three translations, three rotations
  for (int c = 0; c < sk.num_channels(); ++c) {
    for (int f = 0; f < 240; ++f) {
      double want = limbs_only.at(f, c);
      if (c >= root.first_channel && c < root.first_channel + root.num_channels() && f >= 100 && f < 140) {
        const double u = (f - 99) / 41.0;
        want = (1 - u) * s.motion.at(99, c) + u * s.motion.at(140, c);
      }
      ASSERT_NEAR(prior.at(f, c), want, 1e-9) << "channel " << c << " frame " << f;
    }
  }
  Motion none = s.motion;
  EXPECT_EQ(partly_observed_prior(s.subject, used, 0, none, 0), 0);
  EXPECT_EQ(none.values, s.motion.values);
}

TEST(RepairReference, AHiddenPelvisFollowsItsMarkersValidatedSplines) {
  // Pelvis and legs out of view for half a second (frames 200..259), so that only the upper body's
  // markers hold the root. With root_spline_max_s the reference solves those frames with the pelvis
  // markers at their own splines (they validate here: the motion is smooth), and its root comes out far
  // closer to the truth than from the interpolated prior alone. A bar no spline meets turns it off exactly.
  SyntheticTake s = synthetic_take(480);
  MarkerTake broken = s.clean;
  for (const char* label : {"LFWT", "RFWT", "LBWT", "RBWT", "LTHI", "LKNE", "LSHN", "LANK", "LHEE", "LTOE", "LMT5",
                            "RTHI", "RKNE", "RSHN", "RANK", "RHEE", "RTOE", "RMT5"}) {
    const int c = broken.find_marker(label);
    ASSERT_GE(c, 0);
    for (int f = 200; f < 260; ++f) broken.set_valid(f, c, false);
  }
  MatchOptions mo;
  mo.allow_missing = true;
  const MarkerMatch match = match_markers(s.subject.layout, broken, mo);
  const JointTrajectory truth = joint_trajectory(s.subject.skeleton, s.motion);
  auto root_error = [&](const RobustSolveOptions& o) {
    const JointTrajectory t = RobustSolveReference(o).solve(s.subject, broken, match, nullptr, {2, {}}).globals;
    double sum = 0;
    for (int f = 200; f < 260; ++f) sum += (t.at(f, 0).translation - truth.at(f, 0).translation).norm();
    return sum / 60 * s.subject.lab.scale;  // metres
  };
  RobustSolveOptions on, off, unmet;
  off.hidden_fill_max_s = 0;
  unmet.hidden_fill_max_error_m = 1e-12;
  const double with_spline = root_error(on), without = root_error(off);
  EXPECT_LT(with_spline, 0.2 * without) << with_spline << " " << without;
  EXPECT_LT(with_spline, 0.002);  // metres; 11 mm without
  EXPECT_EQ(root_error(unmet), without);
}

// Hides the labelled markers of `take` on frames [first, end).
void hide_markers(MarkerTake& take, std::initializer_list<const char*> labels, int first, int end) {
  for (const char* label : labels) {
    const int c = take.find_marker(label);
    ASSERT_GE(c, 0) << label;
    for (int f = first; f < end; ++f) take.set_valid(f, c, false);
  }
}

// Mean rotation error (degrees) of the robust reference solved from `broken` with `o`, against the
// synthetic truth, over the named joints and frames [first, end).
double reference_rotation_error(const SyntheticTake& s, const MarkerTake& broken, const RobustSolveOptions& o,
                                std::initializer_list<const char*> joints, int first, int end) {
  MatchOptions mo;
  mo.allow_missing = true;
  const MarkerMatch match = match_markers(s.subject.layout, broken, mo);
  const JointTrajectory truth = joint_trajectory(s.subject.skeleton, s.motion);
  const JointTrajectory t = RobustSolveReference(o).solve(s.subject, broken, match, nullptr, {2, {}}).globals;
  double sum = 0;
  int count = 0;
  for (const char* name : joints) {
    const int j = s.subject.skeleton.find_joint(name);
    EXPECT_GE(j, 0) << name;
    for (int f = first; f < end && j >= 0; ++f, ++count)
      sum += Eigen::AngleAxisd(t.at(f, j).rotation.transpose() * truth.at(f, j).rotation).angle();
  }
  return count > 0 ? sum / count * 180 / std::numbers::pi : 0.0;
}

TEST(RepairReference, AHiddenBackFollowsItsMarkersPcaFillValidatedWithTheOcclusionReplayed) {
  // The back's markers (T10, STRN, LFWT: the lowerback's and upperback's own) out of view for 0.6 s
  // (frames 200..271) while the back wobbles faster than a spline over the gap can follow. The limbs and
  // head in view carry that wobble: the PCA fill of the back's markers from them, validated beside the
  // gap with the same three hidden, puts the back far closer to the truth than the interpolated prior
  // alone; with the spline as the only candidate nothing validates and the result is the prior's.
  SyntheticTake s = synthetic_take(480);
  const Skeleton& sk = s.subject.skeleton;
  for (const char* name : {"lowerback", "upperback"}) {
    const int j = sk.find_joint(name);
    ASSERT_GE(j, 0);
    for (int c = 0; c < sk.num_channels(); ++c)
      if (sk.channel_joint(c) == j && is_rotation(sk.channel_dof(c)))
        for (int f = 0; f < 480; ++f) s.motion.at(f, c) += 0.12 * std::sin(2 * std::numbers::pi * 2.5 * f / 120.0 + c);
  }
  s.clean = skin_markers(s.subject, s.motion);
  s.clean.rate = 120.0;
  MarkerTake broken = s.clean;
  hide_markers(broken, {"T10", "STRN", "LFWT"}, 200, 272);
  auto back_error = [&](const RobustSolveOptions& o) {
    return reference_rotation_error(s, broken, o, {"upperback"}, 200, 272);
  };
  RobustSolveOptions pca, spline_only, off;
  // At the bar of 2 cm the spline misses it here; at the default 3 cm it passes it (within 2-3 cm beside
  // the gap) and turns the back 10.0 degrees off against the prior's 6.5 (docs/notes/repair-experiments.md).
  for (RobustSolveOptions* o : {&pca, &spline_only, &off}) o->hidden_fill_max_error_m = 0.02;
  spline_only.hidden_fill_pca = false;
  off.hidden_fill_max_s = 0;
  const double with_pca = back_error(pca), with_spline = back_error(spline_only), without = back_error(off);
  std::printf("upperback %.3f deg with pca, %.3f spline only, %.3f off\n", with_pca, with_spline, without);
  EXPECT_LT(with_pca, 0.5 * without);
  EXPECT_EQ(with_spline, without);
}

TEST(RepairReference, APartlySeenForearmFollowsItsHiddenMarkersValidatedFills) {
  // The left forearm's own markers (LFRM, on the radius) and the wrist's (LWRA, LWRB) out of view for
  // 0.6 s (frames 200..271) while the hand's LFIN stays in view: the forearm's twist and the wrist are
  // left to the interpolated prior and to one marker. Their own splines validate beside the gap on this
  // smooth motion, and the reference solved with them put back comes out closer to the truth.
  SyntheticTake s = synthetic_take(480);
  MarkerTake broken = s.clean;
  hide_markers(broken, {"LFRM", "LWRA", "LWRB"}, 200, 272);
  auto error = [&](const RobustSolveOptions& o) {
    return reference_rotation_error(s, broken, o, {"lradius", "lwrist"}, 200, 272);
  };
  RobustSolveOptions on, off;
  off.hidden_fill_max_s = 0;
  const double with_fills = error(on), without = error(off);
  std::printf("forearm and wrist %.3f deg with the hidden markers' fills, %.3f without\n", with_fills, without);
  EXPECT_LT(with_fills, 0.5 * without);
}

TEST(RepairTake, TheLimbCheckTakesThePcaFillOnlyWhereItValidatesClearlyBetter) {
  // The left arm's markers out of view for half a second (frames 200..259): the limb check validates the
  // bridge, the donor fills, the splines and the PCA fill beside the gap with the arm hidden there too.
  // On this smooth motion the arm's own splines validate to about 1 mm; PCA (from markers weighted by
  // their distance, the arm's nearest being the torso's) 13 times worse for the upper arm's two markers,
  // 27 times for the forearm's and over 100 for the hand's. So PCA is taken at no sensible factor (the
  // default 0.5, or 0 = off), for the upper arm alone at 20, and everywhere it validated at a factor
  // that accepts any error.
  SyntheticTake s = synthetic_take(480);
  MarkerTake broken = s.clean;
  std::vector<int> hidden;
  for (const char* label : {"LUPA", "LELB", "LFRM", "LWRA", "LWRB", "LFIN"}) hidden.push_back(broken.find_marker(label));
  for (int c : hidden) {
    ASSERT_GE(c, 0);
    for (int f = 200; f < 260; ++f) broken.set_valid(f, c, false);
  }
  auto pca_fills = [&](double factor) {
    RepairOptions o;
    o.run.num_threads = 2;
    o.final_solve = false;
    o.fill.limb_check_pca_factor = factor;
    // One pass: a refill would solve the reference again through these very fills, and the donor check
    // then judges the second pass's fill (at 1e9 the upper arm's come out rigid).
    o.refill_passes = 0;
    const RepairResult r = repair_take(s.subject, broken, o);
    std::vector<std::string> labels;
    for (const RepairInterval& iv : r.intervals)
      if (iv.fill == "pca") labels.push_back(s.clean.labels[iv.marker]);
    std::sort(labels.begin(), labels.end());
    return labels;
  };
  EXPECT_TRUE(pca_fills(0.5).empty());
  EXPECT_TRUE(pca_fills(0).empty());
  EXPECT_EQ(pca_fills(20), (std::vector<std::string>{"LELB", "LUPA"}));
  EXPECT_EQ(pca_fills(1e9), (std::vector<std::string>{"LELB", "LFIN", "LFRM", "LUPA", "LWRA", "LWRB"}));
}

TEST(RepairTake, AHiddenLowerBodyIsFilledNoWorseThanItsBridgeAlone) {
  // Pelvis and both legs out of view for half a second (frames 200..259): the reference hangs the legs
  // from a root it can only guess. The limb check validates the bridge, the donor fills and each marker's
  // own spline beside the gap and keeps the best; here that is the spline for some of the leg markers,
  // and the legs come out at least as close as with the bridge alone.
  SyntheticTake s = synthetic_take(480);
  MarkerTake broken = s.clean;
  std::vector<int> hidden;
  for (const char* label : {"LFWT", "RFWT", "LBWT", "RBWT", "LTHI", "LKNE", "LSHN", "LANK", "LHEE", "LTOE", "LMT5",
                            "RTHI", "RKNE", "RSHN", "RANK", "RHEE", "RTOE", "RMT5"})
    hidden.push_back(broken.find_marker(label));
  for (int c : hidden) {
    ASSERT_GE(c, 0);
    for (int f = 200; f < 260; ++f) broken.set_valid(f, c, false);
  }
  RepairOptions on;
  on.run.num_threads = 2;
  on.final_solve = false;
  RepairOptions off = on;
  off.fill.limb_check_factor = 0;
  auto error = [&](const RepairResult& r) {
    double sum = 0;
    for (int c : hidden)
      for (int f = 200; f < 260; ++f) sum += (r.repaired.position(f, c) - s.clean.position(f, c)).norm();
    return sum / (60.0 * hidden.size());
  };
  const RepairResult with_check = repair_take(s.subject, broken, on);
  const RepairResult bridge_only = repair_take(s.subject, broken, off);
  int splines = 0;
  for (const auto& iv : with_check.intervals) splines += iv.fill == "spline";
  EXPECT_GT(splines, 0);
  EXPECT_LE(error(with_check), error(bridge_only) + 1e-4) << error(with_check) << " " << error(bridge_only);
  EXPECT_LT(error(with_check), 0.03);
  // The pelvis was hidden too, so the bridge's validation counts limb_check_hidden_root_factor times:
  // at 0 the bridge always wins, at 1e9 the best other fill does on every leg marker (RTHI too, which
  // the template blends onto the pelvis, so its limb never counts as out of view: every missing interval
  // up to limb_check_any_view_max_s is checked whatever was in view; the pelvis markers are the root's).
  RepairOptions bridge_wins = on, bridge_loses = on;
  bridge_wins.fill.limb_check_hidden_root_factor = 0;
  bridge_loses.fill.limb_check_hidden_root_factor = 1e9;
  auto kinematic_fills = [&](const RepairResult& r) {
    std::string labels;
    int legs = 0;
    for (const auto& iv : r.intervals) {
      const std::string& label = broken.labels[iv.marker];
      if (iv.first > 259 || iv.last < 200 || label.find("WT") != std::string::npos) continue;
      ++legs;
      if (iv.fill == blend_name(BlendKind::kCubic)) labels += label + " ";
    }
    EXPECT_EQ(legs, 14);
    return labels;
  };
  EXPECT_EQ(kinematic_fills(repair_take(s.subject, broken, bridge_wins)),
            "LTHI LKNE LSHN LANK LHEE LTOE LMT5 RTHI RKNE RSHN RANK RHEE RTOE RMT5 ");
  EXPECT_EQ(kinematic_fills(repair_take(s.subject, broken, bridge_loses)), "");
}

TEST(RepairTake, AShortGapOfASeenLimbIsCheckedToo) {
  // A 20-frame gap of LKNE while the rest of the leg is in view, with a subject whose LKNE offset is
  // 40 % too long (a calibration error: the rebuilt knee marker swings off the true path as the knee
  // turns). The limb check now also runs on such short intervals (limb_check_any_view_max_s): a fill
  // validated beside the gap replaces the kinematic one and comes out closer to the truth. (The
  // reference's own hidden-marker fill, which puts LKNE back at its spline for the solve, and the
  // pose-dependent offsets, which learn the wrong offset where LKNE was seen, each already mend this
  // case; both are off here: this test is about the limb check.)
  SyntheticTake s = synthetic_take(480);
  Subject off_subject = s.subject;
  const int knee_marker = off_subject.layout.find("LKNE");
  ASSERT_GE(knee_marker, 0);
  for (auto& a : off_subject.layout.markers[knee_marker].attachments) a.offset *= 1.4;
  MarkerTake broken = s.clean;
  const int c = broken.find_marker("LKNE");
  for (int f = 200; f < 220; ++f) broken.set_valid(f, c, false);
  RepairOptions on;
  on.run.num_threads = 2;
  on.final_solve = false;
  on.robust.hidden_fill_max_s = 0;
  on.fill.pose_offset_ridge = 0;
  RepairOptions seen_limbs_unchecked = on;
  seen_limbs_unchecked.fill.limb_check_any_view_max_s = 0;
  auto result = [&](const RepairOptions& o, double& error) {
    const RepairResult r = repair_take(off_subject, broken, o);
    error = 0;
    for (int f = 200; f < 220; ++f) error += (r.repaired.position(f, c) - s.clean.position(f, c)).norm() / 20;
    for (const auto& iv : r.intervals)
      if (iv.marker == c && iv.first <= 200 && iv.last >= 219) return iv.fill;
    return std::string("none");
  };
  double checked = 0, unchecked = 0;
  EXPECT_EQ(result(seen_limbs_unchecked, unchecked), blend_name(BlendKind::kCubic));
  EXPECT_NE(result(on, checked), blend_name(BlendKind::kCubic));
  EXPECT_GT(unchecked, 0.001);  // metres: the kinematic fill follows the wrong offset
  EXPECT_LT(checked, 0.5 * unchecked) << checked << " " << unchecked;
}

TEST(RepairOutliers, JumpTestPicksTheSwappedHalfOfASymmetricSwap) {
  // Two of the synthetic take's four head markers traded for frames 100..139 (the front pair, then the
  // back pair): every head distance the swap breaks pairs one traded marker with one that is not, so
  // distances alone cannot say which pair is wrong (the tie-break then keeps one pair whichever was
  // traded). The jump test flags exactly the two traded markers over the swap, and with it outlier
  // removal drops them and keeps the other pair, in both cases.
  SyntheticTake s = synthetic_take(240);
  const int m = s.subject.layout.num_markers();
  const int lf = s.subject.layout.find("LFHD"), rf = s.subject.layout.find("RFHD");
  const int lb = s.subject.layout.find("LBHD"), rb = s.subject.layout.find("RBHD");
  ASSERT_TRUE(lf >= 0 && rf >= 0 && lb >= 0 && rb >= 0);
  const MarkerMatch match = match_markers(s.subject.layout, s.clean);
  // Only the head's own distances are checked (as when the other markers' ranges are too wide to
  // tell, as on a calibrated subject of a real take), so the four head markers tie on violations.
  MarkerDistanceRanges ranges =
      MarkerDistanceRanges::from_trajectory(s.subject, joint_trajectory(s.subject.skeleton, s.motion));
  const auto head = [&](int k) { return k == lf || k == rf || k == lb || k == rb; };
  for (int p = 0; p < m; ++p)
    for (int q = 0; q < m; ++q)
      if (!head(p) || !head(q)) {
        ranges.lo[static_cast<std::size_t>(p) * m + q] = 1.0f;  // lo > hi: never seen together, no check
        ranges.hi[static_cast<std::size_t>(p) * m + q] = 0.0f;
      }
  const OutlierOptions options;
  for (int trial = 0; trial < 2; ++trial) {
    const int a = trial == 0 ? lf : lb, b = trial == 0 ? rf : rb;  // traded
    const int c = trial == 0 ? lb : lf, d = trial == 0 ? rb : rf;  // kept
    std::vector<Eigen::Vector3d> x(static_cast<std::size_t>(240) * m);
    std::vector<std::uint8_t> valid(x.size(), 1);
    for (int f = 0; f < 240; ++f)
      for (int k = 0; k < m; ++k) x[static_cast<std::size_t>(f) * m + k] = s.clean.position(f, match.take_column[k]);
    for (int f = 100; f < 140; ++f) std::swap(x[static_cast<std::size_t>(f) * m + a], x[static_cast<std::size_t>(f) * m + b]);
    const std::vector<std::uint8_t> suspect = jump_suspects(s.subject, x, valid, 240, 120.0, options);
    for (int f = 0; f < 240; ++f)
      for (int k = 0; k < m; ++k) {
        const bool want = (k == a || k == b) && f >= 100 && f < 140;
        ASSERT_EQ(suspect[static_cast<std::size_t>(f) * m + k] != 0, want)
            << trial << " " << s.subject.layout.markers[k].label << " " << f;
      }
    std::vector<std::uint8_t> v = valid;
    remove_outlier_markers(ranges, x, v, 240, options, 2, &suspect);
    for (int f = 100; f < 140; ++f) {
      const std::uint8_t* row = v.data() + static_cast<std::size_t>(f) * m;
      ASSERT_TRUE(!row[a] && !row[b] && row[c] && row[d]) << trial << " " << f;
    }
    if (trial == 1) {
      const std::vector<std::uint8_t> short_suspect(suspect.begin(), suspect.end() - m);
      EXPECT_THROW(remove_outlier_markers(ranges, x, v, 240, options, 2, &short_suspect), Error);
    }
  }
  // Off, nothing is suspect.
  OutlierOptions off;
  off.jump_m = 0;
  std::vector<Eigen::Vector3d> x(static_cast<std::size_t>(240) * m, Eigen::Vector3d::Zero());
  std::vector<std::uint8_t> valid(x.size(), 1);
  const std::vector<std::uint8_t> none = jump_suspects(s.subject, x, valid, 240, 120.0, off);
  EXPECT_EQ(std::count(none.begin(), none.end(), 1), 0);
}

TEST(RepairDonorCheck, AFillThatBreaksARigidClusterIsReplacedByTheRigidFill) {
  // A marker of a rigid cluster of four turning in space; its interval was filled 8 cm off in the middle
  // (a reference that turned the segment the wrong way). The three others stayed rigid with it around
  // the interval and the rigid fill validates on the frames beside it, so the rigid fill replaces it.
  const int n = 400;
  MarkerTake take(n, 5);
  take.rate = 120;
  take.labels = {"A", "B", "C", "D", "E"};
  const Eigen::Vector3d local[4] = {{0.08, 0.05, 0}, {0.08, -0.05, 0}, {-0.08, 0.06, 0.02}, {-0.07, -0.06, 0.03}};
  auto truth = [&](int f, int k) -> Eigen::Vector3d {
    const double t = f / 120.0;
    if (k == 4) return Eigen::Vector3d(std::sin(3 * t), std::cos(2 * t), 1.0);  // unrelated
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.9 * std::sin(1.3 * t), Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(0.4 * std::sin(2.1 * t), Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    return Eigen::Vector3d(0.5 * t, 0.2 * std::sin(t), 1.6) + r * local[k];
  };
  for (int f = 0; f < n; ++f)
    for (int k = 0; k < 5; ++k) take.set(f, k, truth(f, k));
  RepairInterval iv;
  iv.marker = 2;
  iv.first = 150;
  iv.last = 199;
  iv.fill = "kinematic-cubic";
  MarkerTake out = take;
  MarkerTake unmarked = take;
  for (int f = iv.first; f <= iv.last; ++f) {
    unmarked.set_valid(f, 2, false);
    const double bump = std::sin(std::numbers::pi * (f - 149) / 51.0);
    out.set(f, 2, truth(f, 2) + Eigen::Vector3d(0, 0, 0.08 * bump));
  }
  const std::vector<int> all = {0, 1, 2, 3, 4};
  IntervalFillOptions o;
  RepairInterval checked = iv;
  EXPECT_TRUE(check_fill_against_donors(unmarked, all, checked, o, out));
  EXPECT_EQ(checked.fill, "rigid");
  for (int f = iv.first; f <= iv.last; ++f) EXPECT_LT((out.position(f, 2) - truth(f, 2)).norm(), 1e-9) << f;
  // A fill that keeps to the cluster is left as it is; so is any fill when the check is off or the
  // interval is longer than donor_check_max_s.
  RepairInterval again = iv;
  EXPECT_FALSE(check_fill_against_donors(unmarked, all, again, o, out));
  EXPECT_EQ(again.fill, "kinematic-cubic");
  MarkerTake off = take;
  for (int f = iv.first; f <= iv.last; ++f) off.position(f, 2) += Eigen::Vector3d(0, 0, 0.08);
  IntervalFillOptions shorter = o;
  shorter.donor_check_max_s = 0.2;
  EXPECT_FALSE(check_fill_against_donors(unmarked, all, again, shorter, off));
  // Only unrelated markers as candidates: nothing rigid to check against.
  EXPECT_FALSE(check_fill_against_donors(unmarked, {4}, again, o, off));
  // A missing interval's fill 15 cm from the cluster on average (beyond donor_check_max_deviation_m,
  // 7.5 cm): the reference saw the marker move away from it, and the fill stays. The same fill of
  // observed samples (a swap) is replaced, and so is the missing one without the cap.
  MarkerTake far = take;
  for (int f = iv.first; f <= iv.last; ++f) far.position(f, 2) += Eigen::Vector3d(0, 0.15, 0);
  RepairInterval missing = iv;
  EXPECT_FALSE(check_fill_against_donors(unmarked, all, missing, o, far));
  EXPECT_EQ(missing.fill, "kinematic-cubic");
  EXPECT_NEAR((far.position(170, 2) - truth(170, 2)).norm(), 0.15, 1e-12);
  RepairInterval swapped = iv;
  swapped.reason = IntervalReason::kFarFromReference;
  MarkerTake far_swap = far;
  EXPECT_TRUE(check_fill_against_donors(unmarked, all, swapped, o, far_swap));
  EXPECT_EQ(swapped.fill, "rigid");
  EXPECT_LT((far_swap.position(170, 2) - truth(170, 2)).norm(), 1e-9);
  // Neighbours all on the marker's own bone are rigid with it whatever the limb does: no cap.
  const std::vector<int> one_bone = {3, 3, 3, 3, 7};
  RepairInterval on_bone = iv;
  MarkerTake far_bone = far;
  EXPECT_TRUE(check_fill_against_donors(unmarked, all, on_bone, o, far_bone, &one_bone));
  EXPECT_LT((far_bone.position(170, 2) - truth(170, 2)).norm(), 1e-9);
  const std::vector<int> two_bones = {3, 3, 3, 4, 7};
  RepairInterval off_bone = iv;
  MarkerTake far_two = far;
  EXPECT_FALSE(check_fill_against_donors(unmarked, all, off_bone, o, far_two, &two_bones));
  IntervalFillOptions uncapped = o;
  uncapped.donor_check_max_deviation_m = 0;
  EXPECT_TRUE(check_fill_against_donors(unmarked, all, missing, uncapped, far));
  EXPECT_LT((far.position(170, 2) - truth(170, 2)).norm(), 1e-9);
  // Just under the cap (7 cm off on average) the rigid fill still replaces it.
  MarkerTake near = take;
  for (int f = iv.first; f <= iv.last; ++f) near.position(f, 2) += Eigen::Vector3d(0, 0.07, 0);
  RepairInterval under = iv;
  EXPECT_TRUE(check_fill_against_donors(unmarked, all, under, o, near));
  // A neighbour that leaves the cluster inside the interval (its distance to A grows by up to 10 cm,
  // beyond donor_check_max_spread_m): they were rigid with the marker beside it, not through it, and
  // the fill stays. Without the bar the rigid fill replaces it.
  MarkerTake bent = unmarked;
  for (int f = iv.first; f <= iv.last; ++f)
    bent.position(f, 3) += 0.10 * std::sin(std::numbers::pi * (f - 149) / 51.0) * (truth(f, 3) - truth(f, 0)).normalized();
  MarkerTake kept = out;
  for (int f = iv.first; f <= iv.last; ++f) kept.position(f, 2) = truth(f, 2) + Eigen::Vector3d(0, 0, 0.05);
  const MarkerTake kept_before = kept;
  RepairInterval deformed = iv;
  EXPECT_FALSE(check_fill_against_donors(bent, all, deformed, o, kept));
  EXPECT_EQ(deformed.fill, "kinematic-cubic");
  for (int f = iv.first; f <= iv.last; ++f) EXPECT_EQ(kept.position(f, 2), kept_before.position(f, 2));
  IntervalFillOptions no_spread_bar = o;
  no_spread_bar.donor_check_max_spread_m = 0;
  EXPECT_TRUE(check_fill_against_donors(bent, all, deformed, no_spread_bar, kept));
  // A short take (frames 110-249): no 50-frame span fits beside the interval (now 40-89), so the rigid
  // fill is validated on 25-frame spans and still replaces the fill; with full-length spans only, it
  // cannot be validated and the fill stays.
  const int first_kept = 110, short_n = 140;
  MarkerTake short_unmarked(short_n, 5), short_out(short_n, 5);
  short_unmarked.rate = short_out.rate = take.rate;
  short_unmarked.labels = short_out.labels = take.labels;
  for (int f = 0; f < short_n; ++f)
    for (int k = 0; k < 5; ++k) {
      if (unmarked.valid(f + first_kept, k)) short_unmarked.set(f, k, unmarked.position(f + first_kept, k));
      short_out.set(f, k, out.position(f + first_kept, k));
    }
  for (int f = iv.first; f <= iv.last; ++f)  // the 8 cm bump again
    short_out.position(f - first_kept, 2) = truth(f, 2) + Eigen::Vector3d(0, 0, 0.08 * std::sin(std::numbers::pi * (f - 149) / 51.0));
  RepairInterval short_iv = iv;
  short_iv.first -= first_kept;
  short_iv.last -= first_kept;
  IntervalFillOptions full_spans = o;
  full_spans.donor_check_min_validation_frames = 0;
  RepairInterval unvalidated = short_iv;
  MarkerTake short_kept = short_out;
  EXPECT_FALSE(check_fill_against_donors(short_unmarked, all, unvalidated, full_spans, short_kept));
  // Short spans are trusted only from neighbours near the marker: with a bar closer than any of them the
  // fill stays, with none (0) it is replaced as with the default's 60 cm.
  IntervalFillOptions near_only = o;
  near_only.donor_check_short_span_max_distance_m = 1e-3;
  RepairInterval too_far = short_iv;
  MarkerTake far_kept = short_out;
  EXPECT_FALSE(check_fill_against_donors(short_unmarked, all, too_far, near_only, far_kept));
  IntervalFillOptions no_distance_bar = o;
  no_distance_bar.donor_check_short_span_max_distance_m = 0;
  RepairInterval unbarred = short_iv;
  MarkerTake unbarred_out = short_out;
  EXPECT_TRUE(check_fill_against_donors(short_unmarked, all, unbarred, no_distance_bar, unbarred_out));
  RepairInterval validated = short_iv;
  EXPECT_TRUE(check_fill_against_donors(short_unmarked, all, validated, o, short_out));
  EXPECT_EQ(validated.fill, "rigid");
  for (int f = short_iv.first; f <= short_iv.last; ++f)
    EXPECT_LT((short_out.position(f, 2) - truth(f + first_kept, 2)).norm(), 1e-9) << f;
}

TEST(RepairTake, AWholeLegOutOfViewIsBridgedAndTheLimbCheckActsOnlyThere) {
  // Every left-leg marker gone for half a second. The exact subject's reference bridges the leg between
  // its two observed poses; the limb check compares that bridge with donor fills on the spans beside the
  // gap. On this smooth motion both are about as good (a donor fill or the marker's own spline for some
  // markers, within a few mm of the bridge), and the leg stays within 3 cm. With a factor that accepts
  // any other fill, exactly the leg's intervals get one (not the lone wrist gap, whose limb the
  // reference saw: with limb_check_any_view_max_s at the 0.25 s it had before the local fill joined the
  // candidates, the rule for seen limbs leaves that 0.33 s gap alone).
  SyntheticTake s = synthetic_take(480);
  MarkerTake broken = s.clean;
  std::vector<int> leg;
  for (const char* label : {"LTHI", "LKNE", "LSHN", "LANK", "LHEE", "LTOE", "LMT5"}) leg.push_back(broken.find_marker(label));
  for (int c : leg) {
    ASSERT_GE(c, 0);
    for (int f = 200; f < 260; ++f) broken.set_valid(f, c, false);
  }
  const int wrist = broken.find_marker("RWRA");
  for (int f = 300; f < 340; ++f) broken.set_valid(f, wrist, false);
  RepairOptions opt;
  opt.run.num_threads = 2;
  opt.final_solve = false;
  opt.fill.limb_check_any_view_max_s = 0.25;
  auto leg_error = [&](const RepairResult& r, double& worst) {
    double sum = 0;
    worst = 0;
    for (int c : leg)
      for (int f = 200; f < 260; ++f) {
        const double e = (r.repaired.position(f, c) - s.clean.position(f, c)).norm();
        sum += e;
        worst = std::max(worst, e);
      }
    return sum / (60.0 * leg.size());
  };
  RepairOptions off = opt;
  off.fill.limb_check_factor = 0;
  double worst_on = 0, worst_off = 0;
  const double mean_on = leg_error(repair_take(s.subject, broken, opt), worst_on);
  const double mean_off = leg_error(repair_take(s.subject, broken, off), worst_off);
  EXPECT_LT(worst_on, 0.03);
  EXPECT_LT(worst_off, 0.03);
  EXPECT_LT(mean_on, 1.2 * mean_off + 0.001);
  opt.fill.limb_check_factor = 1e9;
  opt.fill.donor_check_m = 0;
  const RepairResult any = repair_take(s.subject, broken, opt);
  int replaced = 0;
  for (const auto& iv : any.intervals) {
    if (iv.fill == "kinematic-cubic") continue;
    EXPECT_NE(std::find(leg.begin(), leg.end(), iv.marker), leg.end()) << broken.labels[iv.marker];
    EXPECT_TRUE(iv.fill == "pattern" || iv.fill == "rigid" || iv.fill == "spline" || iv.fill == "local") << iv.fill;
    ++replaced;
  }
  EXPECT_EQ(replaced, static_cast<int>(leg.size()));
}

TEST(RepairTake, TheLimbCheckValidatesALongGapOfAShortTakeOnShorterSpans) {
  // A 240-frame wrist gap in a 480-frame take: no span as long as the gap fits on either side of it
  // (150 frames before, 89 after). The limb check then tries spans as long as its first and last halves
  // (limb_check_min_validation_frames), with only the fills from the marker's neighbours, which err
  // about as much on a short span as on a long one; an interpolation (spline, pattern) would look better
  // there than it is. With a factor that takes any such fill, the gap gets one; with only full-length
  // spans it keeps the kinematic fill.
  SyntheticTake s = synthetic_take(480);
  MarkerTake broken = s.clean;
  const int wrist = broken.find_marker("RWRA");
  ASSERT_GE(wrist, 0);
  for (int f = 150; f < 390; ++f) broken.set_valid(f, wrist, false);
  RepairOptions opt;
  opt.run.num_threads = 2;
  opt.final_solve = false;
  opt.fill.donor_check_m = 0;
  opt.fill.limb_check_factor = 1e9;
  auto wrist_fill = [&](const RepairOptions& o) {
    const RepairResult r = repair_take(s.subject, broken, o);
    for (const auto& iv : r.intervals)
      if (iv.marker == wrist && iv.first <= 150 && iv.last >= 389) return iv.fill;
    return std::string("none");
  };
  const std::string shorter = wrist_fill(opt);
  EXPECT_TRUE(shorter == "rigid" || shorter == "local") << shorter;
  opt.fill.limb_check_min_validation_frames = 0;
  EXPECT_EQ(wrist_fill(opt), "kinematic-cubic");
  // Shorter spans down to the bar only: the halves (120 frames) are under a bar of 121.
  opt.fill.limb_check_min_validation_frames = 121;
  EXPECT_EQ(wrist_fill(opt), "kinematic-cubic");
  opt.fill.limb_check_min_validation_frames = 120;
  EXPECT_NE(wrist_fill(opt), "kinematic-cubic");
}

TEST(RepairTake, TheFilledNeighboursCheckUsesANeighbourThatWasOutOfViewAtTimes) {
  // A rigid body of four markers turning and moving: A, B, S and the target T. T is missing for frames
  // 150-249 and S for 190-219 inside that, where `out` holds S as the repair filled it (here: exactly).
  // The limb check's fills from markers in view throughout have only A and B there, too few for a frame;
  // the filled neighbours' check takes S as filled, validates the local fill on the bridge's 100-frame
  // spans (under 1 mm against the bridge's 1 cm) and puts T back on the body, where `out` had it 3 cm off.
  const int n = 500;
  const std::vector<Eigen::Vector3d> body = {{0, 0, 0}, {0.2, 0, 0}, {0.05, 0.02, 0.3}, {0.15, 0.08, 0.01}};
  MarkerTake truth(n, 4);
  truth.rate = 100;
  truth.labels = {"A", "B", "S", "T"};
  for (int f = 0; f < n; ++f) {
    const double t = f / 100.0;
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.8 * std::sin(1.3 * t), Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(0.4 * std::sin(2.1 * t), Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    const Eigen::Vector3d p(0.5 * t, 0.1 * std::sin(t), 0.05 * std::cos(3 * t));
    for (int k = 0; k < 4; ++k) truth.set(f, k, r * body[static_cast<std::size_t>(k)] + p);
    truth.position(f, 3).x() += 0.0005 * std::sin(0.7 * f);  // skin wobble: the body is not exactly rigid
  }
  const int target = 3, s_col = 2;
  MarkerTake unmarked = truth;
  for (int f = 150; f <= 249; ++f) unmarked.set_valid(f, target, false);
  for (int f = 190; f <= 219; ++f) unmarked.set_valid(f, s_col, false);
  MarkerTake out = truth;
  for (int f = 150; f <= 249; ++f) out.position(f, target) += Eigen::Vector3d(0, 0, 0.03);
  const std::vector<int> columns = {0, 1, 2, 3};
  RepairInterval iv;
  iv.marker = target;
  iv.first = 150;
  iv.last = 249;
  iv.reason = IntervalReason::kMissing;
  iv.fill = "kinematic-cubic";
  const BridgeValidation bridge{0.01, 100};
  IntervalFillOptions o;

  // The limb check's own candidates cannot use S: none of them fills (fewer than 3 neighbours in view).
  FillOptions in_view;
  in_view.donors = {0, 1};
  EXPECT_FALSE(fill_span(unmarked, target, 150, 249, FillMethod::kLocal, in_view).filled);

  MarkerTake filled = out, replaced_out = out;
  RepairInterval replaced = iv;
  EXPECT_TRUE(check_filled_neighbours(unmarked, columns, replaced, bridge, o, filled, replaced_out));
  EXPECT_EQ(replaced.fill, "local");
  for (int f = 150; f <= 249; ++f) EXPECT_LT((replaced_out.position(f, target) - truth.position(f, target)).norm(), 1e-3) << f;
  // `filled` is given back as `out` now holds it, every sample valid.
  for (int f = 0; f < n; ++f)
    for (int k = 0; k < 4; ++k) {
      ASSERT_TRUE(filled.valid(f, k));
      EXPECT_EQ(filled.position(f, k), replaced_out.position(f, k));
    }

  // A bridge that validated better than the local fill (its error times the factor under the wobble's
  // 0.3 mm) keeps the blend.
  IntervalFillOptions strict = o;
  strict.filled_neighbours_factor = 0.01;
  MarkerTake kept_out = out, kept_filled = out;
  RepairInterval kept = iv;
  EXPECT_FALSE(check_filled_neighbours(unmarked, columns, kept, bridge, strict, kept_filled, kept_out));
  EXPECT_EQ(kept.fill, "kinematic-cubic");
  EXPECT_EQ(kept_out.position(200, target), out.position(200, target));
  // S out of view for 30 of the interval's 100 frames: a bar of 0.71 leaves it out, and with only A and B
  // there is no frame; 0.7 takes it.
  IntervalFillOptions seen_bar = o;
  seen_bar.filled_neighbours_min_seen = 0.71;
  kept_out = out, kept_filled = out, kept = iv;
  EXPECT_FALSE(check_filled_neighbours(unmarked, columns, kept, bridge, seen_bar, kept_filled, kept_out));
  seen_bar.filled_neighbours_min_seen = 0.7;
  kept_out = out, kept_filled = out, kept = iv;
  EXPECT_TRUE(check_filled_neighbours(unmarked, columns, kept, bridge, seen_bar, kept_filled, kept_out));
  // No bridge validation (the limb check validated nothing): nothing to compare with.
  kept_out = out, kept_filled = out, kept = iv;
  EXPECT_FALSE(check_filled_neighbours(unmarked, columns, kept, BridgeValidation{}, o, kept_filled, kept_out));

  // Out-of-range options are refused with their name.
  RepairOptions bad;
  bad.fill.filled_neighbours_min_seen = 1.5;
  try {
    bad.validate();
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("filled_neighbours_min_seen"), std::string::npos) << e.what();
  }
}

TEST(RepairTake, TheLimbCheckReplacesAFillThatMovesFasterThanItsMarkerWasSeen) {
  // A 60-frame wrist gap whose kinematic fill in `out` zigzags by 5 cm a frame (12 m/s at 120 Hz), as a
  // reference that turned an arm over would: the exact subject's bridge validates perfectly beside the
  // interval, so without the speed bar the fill stays. With it, where a later pass fills the interval
  // again, the best candidate that moves no faster than 1.5 times the wrist ever moved where seen
  // stands in, and lies on the true path; in the last pass it must also validate within 2 times the
  // bridge, which no marker-level fill does against an exact bridge: the fill stays.
  SyntheticTake s = synthetic_take(480);
  const JointTrajectory reference = joint_trajectory(s.subject.skeleton, s.motion);
  const MarkerTake& clean = s.clean;
  const int wrist = clean.find_marker("RWRA");
  ASSERT_GE(wrist, 0);
  std::vector<int> take_column;
  for (const auto& marker : s.subject.layout.markers) take_column.push_back(clean.find_marker(marker.label));
  MarkerTake unmarked = clean, out = clean;
  for (int f = 200; f <= 259; ++f) {
    unmarked.set_valid(f, wrist, false);
    out.position(f, wrist) += Eigen::Vector3d(0, 0, f % 2 == 0 ? 0.05 : -0.05);
  }
  const std::vector<ObservedSpeed> observed = observed_speeds(unmarked);
  const double fastest = observed[static_cast<std::size_t>(wrist)].fastest;
  ASSERT_GT(fastest, 0.1);
  ASSERT_LT(fastest, 5.0);
  std::vector<Eigen::Vector3d> zigzag;
  for (int f = 200; f <= 259; ++f) zigzag.push_back(out.position(f, wrist));
  EXPECT_GT(fill_speed(unmarked, wrist, 200, 259, zigzag), 10.0);
  const std::vector<int> no_root;
  const LimbCheckInputs in{s.subject, reference, unmarked, take_column, no_root, 0, &observed, true};
  RepairInterval iv;
  iv.marker = wrist;
  iv.first = 200;
  iv.last = 259;
  iv.reason = IntervalReason::kMissing;
  iv.fill = "kinematic-cubic";
  const int k = static_cast<int>(std::find(take_column.begin(), take_column.end(), wrist) - take_column.begin());

  IntervalFillOptions off;
  off.speed_check_factor = 0;
  RepairInterval kept = iv;
  MarkerTake kept_out = out;
  EXPECT_FALSE(check_unobserved_limb(in, k, kept, off, kept_out));
  EXPECT_EQ(kept.fill, "kinematic-cubic");
  EXPECT_EQ(kept_out.position(230, wrist), out.position(230, wrist));

  IntervalFillOptions o;
  RepairInterval replaced = iv;
  MarkerTake replaced_out = out;
  BridgeValidation bridge{0.5, 60};
  EXPECT_TRUE(check_unobserved_limb(in, k, replaced, o, replaced_out, &bridge));
  EXPECT_NE(replaced.fill, "kinematic-cubic");
  EXPECT_LT(bridge.error_m, 0);  // settled: the filled neighbours' check leaves it
  std::vector<Eigen::Vector3d> fill;
  double worst = 0;
  for (int f = 200; f <= 259; ++f) {
    fill.push_back(replaced_out.position(f, wrist));
    worst = std::max(worst, (replaced_out.position(f, wrist) - clean.position(f, wrist)).norm());
  }
  EXPECT_LE(fill_speed(unmarked, wrist, 200, 259, fill), o.speed_check_factor * fastest);
  EXPECT_LT(worst, 0.02) << replaced.fill;
  // A bone seen for fewer pairs of frames than speed_check_min_seen_lengths times the interval: no bar.
  IntervalFillOptions unseen = o;
  unseen.speed_check_min_seen_lengths = 1e6;
  RepairInterval unchecked = iv;
  MarkerTake unchecked_out = out;
  EXPECT_FALSE(check_unobserved_limb(in, k, unchecked, unseen, unchecked_out));
  // The last pass: the candidates validate worse than twice the exact bridge's ~0.
  const LimbCheckInputs last{s.subject, reference, unmarked, take_column, no_root, 0, &observed, false};
  RepairInterval final_kept = iv;
  MarkerTake final_out = out;
  EXPECT_FALSE(check_unobserved_limb(last, k, final_kept, o, final_out));
  EXPECT_EQ(final_kept.fill, "kinematic-cubic");
  EXPECT_EQ(final_out.position(230, wrist), out.position(230, wrist));
}

TEST(RepairMethods, TheHarnessRowsNeedASubjectAndNameThemselves) {
  const auto methods = make_repair_methods();
  ASSERT_GE(methods.size(), 2u);
  EXPECT_EQ(methods[0]->name(), "reference-robust");
  EXPECT_EQ(methods[1]->name(), "kinematic-robust");
  SyntheticTake s = synthetic_take(30);
  EXPECT_THROW(methods[1]->repair(s.clean, {}), Error);
  RepairContext ctx;
  ctx.subject = &s.subject;
  ctx.num_threads = 1;
  const MarkerTake out = methods[1]->repair(s.clean, ctx);
  EXPECT_EQ(out.num_frames(), 30);
  EXPECT_EQ(out.labels, s.clean.labels);
  // The shipped model is in the source tree, so the neural rows are there and run.
  std::vector<std::string> names;
  for (const auto& m : methods) names.push_back(m->name());
  const std::vector<std::string> expected = {"reference-robust", "kinematic-robust", "kinematic-robust-quintic",
                                             "reference-neural", "kinematic-neural"};
  EXPECT_EQ(names, expected);
  MarkerTake broken = s.clean;
  for (int f = 10; f < 20; ++f) broken.set_valid(f, 3, false);
  const MarkerTake neural = methods[4]->repair(broken, ctx);
  for (int f = 10; f < 20; ++f) EXPECT_TRUE(neural.valid(f, 3));
}

TEST(RepairSlow, RealGapsOf01_01AreAllFilled) {
  KINREPAIR_REQUIRE_DATA();
  const c3d::C3dFile file = c3d::read(testing::data_file("takes/cmu-01_01/01_01.c3d"));
  const MarkerTake take = c3d::to_marker_take(file);
  const Subject subject = load_template("cmu41");
  RepairOptions opt;
  opt.final_solve = false;
  const RepairResult r = repair_take(subject, take, opt);
  // Independently: count the input's missing samples of layout markers; every one must be filled.
  MatchOptions mo;
  mo.allow_missing = true;
  const MarkerMatch match = match_markers(subject.layout, take, mo);
  long missing_before = 0;
  for (int k = 0; k < subject.layout.num_markers(); ++k) {
    const int c = match.take_column[k];
    if (c < 0) continue;
    missing_before += take.missing_frames(c);
    EXPECT_EQ(r.repaired.missing_frames(c), 0) << take.labels[c];
  }
  EXPECT_GT(missing_before, 0);
}

TEST(RepairSlow, TheRefillPassBringsTheMediumAndLongGapsOfARealTakeCloser) {
  // 01_01 with 8 % of its samples hidden in gaps (the evaluation's `gaps` profile, seed 1), repaired with
  // its subject calibrated from its markers (as in the accuracy suite), with and without the refill
  // pass. Scored here, against the clean take, over the hidden samples of the medium and long gaps (the
  // ones the refill fills again).
  KINREPAIR_REQUIRE_DATA();
  const MarkerTake clean = c3d::to_marker_take(c3d::read(testing::data_file("takes/cmu-01_01/01_01.c3d")));
  const Subject subject = calibrate_from_markers(clean, load_template("cmu41")).subject;
  const Corruption broken = corrupt_take(clean, CorruptionProfile::named("gaps"), 1);
  auto error = [&](int passes) {
    RepairOptions o;
    o.run.num_threads = 2;
    o.final_solve = false;
    o.refill_passes = passes;
    const RepairResult r = repair_take(subject, broken.take, o);
    EXPECT_EQ(r.refill_passes, passes);
    double sum = 0.0;
    long samples = 0;
    for (const CorruptedInterval& ci : broken.intervals) {
      if (ci.kind != CorruptionKind::kGap || ci.bucket == GapBucket::kShort) continue;
      for (int f = ci.first; f <= ci.last; ++f) {
        EXPECT_TRUE(r.repaired.valid(f, ci.marker));
        sum += (r.repaired.position(f, ci.marker) - clean.position(f, ci.marker)).norm();
        ++samples;
      }
    }
    EXPECT_GT(samples, 1000);
    return sum / std::max(1L, samples);
  };
  const double without = error(0), with = error(1);
  std::printf("medium and long gaps of 01_01: %.2f mm with the refill, %.2f mm without\n", 1e3 * with, 1e3 * without);
  EXPECT_LT(with, 0.95 * without);
}

}  // namespace
}  // namespace kinrepair
