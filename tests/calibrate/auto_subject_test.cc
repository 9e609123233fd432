// The automatic subject (calibrate/auto_subject.h): on a hand-made skeleton whose bones, joint centres
// and motion are known exactly, and on real takes (CMU 01_01, Qualisys Walking_Hybrid_1_1).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "kinrepair/calibrate/auto_subject.h"
#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/core/error.h"
#include "kinrepair/skeleton/forward_kinematics.h"
#include "kinrepair/solve/solver.h"
#include "kinrepair/subject/skinning.h"
#include "kinrepair/subject/subject.h"
#include "test_support.h"
#include "subject/subject_json.h"

namespace kinrepair {
namespace {

using Eigen::Vector3d;

// The hand-made truth: a pelvis (4 markers), two legs of thigh + shank (3 markers each, ball joints at
// hip and knee) and a prop (3 markers) that moves on its own, a metre away. Metres, Z up, lab = skeleton.
struct Truth {
  Subject subject;
  Motion motion;
  MarkerTake take;
  std::map<std::string, std::string> bone_of;  // marker label -> true joint name
};

Joint make_joint(const std::string& name, int parent, const Vector3d& offset, std::vector<Dof> channels) {
  Joint j;
  j.name = name;
  j.parent = parent;
  j.offset = offset;
  j.channels = std::move(channels);
  return j;
}

// knee_hinge: the knees turn about their x axis only (one channel).
// prop_at: the prop's rest offset from the pelvis.
Truth make_truth(bool knee_hinge = false, int frames = 800, const Vector3d& prop_at = Vector3d(1.0, 0, 0.2)) {
  Truth t;
  const std::vector<Dof> ball = {Dof::kRx, Dof::kRy, Dof::kRz};
  const std::vector<Dof> knee = knee_hinge ? std::vector<Dof>{Dof::kRx} : ball;
  const std::vector<Dof> six = {Dof::kTx, Dof::kTy, Dof::kTz, Dof::kRz, Dof::kRy, Dof::kRx};
  std::vector<Joint> joints = {
      make_joint("pelvis", -1, Vector3d::Zero(), six),
      make_joint("lhip", 0, Vector3d(0.1, 0, -0.05), ball),
      make_joint("lknee", 1, Vector3d(0, 0, -0.4), knee),
      make_joint("rhip", 0, Vector3d(-0.1, 0, -0.05), ball),
      make_joint("rknee", 3, Vector3d(0, 0, -0.4), knee),
      make_joint("prop", 0, prop_at, six),
  };
  t.subject.name = "truth";
  t.subject.skeleton = Skeleton(std::move(joints), 1.0);
  auto add = [&](const std::string& label, const std::string& joint, const Vector3d& offset) {
    LayoutMarker m;
    m.label = label;
    m.attachments = {{t.subject.skeleton.find_joint(joint), 1.0, offset}};
    t.subject.layout.markers.push_back(m);
    t.bone_of[label] = joint;
  };
  add("PEL1", "pelvis", Vector3d(0.12, 0.05, 0.0));
  add("PEL2", "pelvis", Vector3d(-0.12, 0.05, 0.0));
  add("PEL3", "pelvis", Vector3d(0.08, -0.1, 0.02));
  add("PEL4", "pelvis", Vector3d(-0.08, -0.1, 0.06));
  for (const char* side : {"L", "R"}) {
    const double s = side[0] == 'L' ? 1.0 : -1.0;
    const std::string hip = side[0] == 'L' ? "lhip" : "rhip", kn = side[0] == 'L' ? "lknee" : "rknee";
    add(std::string(side) + "TH1", hip, Vector3d(s * 0.05, 0.03, -0.1));
    add(std::string(side) + "TH2", hip, Vector3d(s * 0.06, -0.04, -0.22));
    add(std::string(side) + "TH3", hip, Vector3d(s * 0.04, 0.05, -0.33));
    add(std::string(side) + "SH1", kn, Vector3d(s * 0.04, 0.04, -0.1));
    add(std::string(side) + "SH2", kn, Vector3d(s * 0.05, -0.03, -0.25));
    add(std::string(side) + "SH3", kn, Vector3d(s * -0.03, 0.05, -0.36));
  }
  add("PROP1", "prop", Vector3d(0.1, 0, 0));
  add("PROP2", "prop", Vector3d(0, 0.12, 0));
  add("PROP3", "prop", Vector3d(0, 0, 0.08));
  t.subject.validate();

  // Sums of sines with unrelated frequencies: every channel moves, none in step with another.
  const Skeleton& sk = t.subject.skeleton;
  t.motion = Motion(frames, sk.num_channels(), 0.01);
  for (int f = 0; f < frames; ++f) {
    const double time = 0.01 * f;
    for (int c = 0; c < sk.num_channels(); ++c) {
      const double w = 0.7 + 0.37 * c, ph = 0.9 * c;
      const int j = sk.channel_joint(c);
      double v = 0.5 * std::sin(w * time + ph) + 0.15 * std::sin(2.3 * w * time + 0.5 * ph);
      if (j == 0 && is_translation(sk.channel_dof(c))) v = 0.6 * v + (sk.channel_dof(c) == Dof::kTz ? 1.0 : 0.0);
      if (j == 0 && is_rotation(sk.channel_dof(c)) && sk.channel_dof(c) != Dof::kRz) v *= 0.4;  // a body stays upright
      if (sk.joint(j).name == "prop" && is_translation(sk.channel_dof(c))) v *= 0.3;
      t.motion.at(f, c) = v;
    }
  }
  t.take = skin_markers(t.subject, t.motion);
  t.take.rate = 100.0;
  return t;
}

const Truth& truth() {
  static const Truth t = make_truth();
  return t;
}

const AutoSubject& found() {
  static const AutoSubject a = build_auto_subject(truth().take);
  return a;
}

const AutoSegment* segment_with(const AutoSubjectReport& r, const std::string& label) {
  for (const auto& s : r.segments)
    if (std::find(s.markers.begin(), s.markers.end(), label) != s.markers.end()) return &s;
  return nullptr;
}

// Rigid fit of a segment's layout offsets (its joint frame) to the markers' lab positions at frame f:
// the joint origin, the found joint centre, in the lab. Eigen's Umeyama, not the library's own Kabsch.
Vector3d centre_at(const Subject& s, int joint, const MarkerTake& take, int f) {
  std::vector<Vector3d> local, lab;
  for (const auto& m : s.layout.markers) {
    if (m.attachments[0].joint != joint) continue;
    local.push_back(m.attachments[0].offset);
    lab.push_back(take.position(f, take.find_marker(m.label)));
  }
  Eigen::Matrix3Xd a(3, local.size()), b(3, lab.size());
  for (std::size_t i = 0; i < local.size(); ++i) a.col(static_cast<Eigen::Index>(i)) = local[i], b.col(static_cast<Eigen::Index>(i)) = lab[i];
  const Eigen::Matrix4d m = Eigen::umeyama(a, b, false);
  return m.topRightCorner<3, 1>();
}

std::set<std::set<std::string>> groups_of(const AutoSubjectReport& r) {
  std::set<std::set<std::string>> out;
  for (const auto& s : r.segments) out.insert(std::set<std::string>(s.markers.begin(), s.markers.end()));
  return out;
}

std::set<std::set<std::string>> true_groups(const Truth& t) {
  std::map<std::string, std::set<std::string>> by_bone;
  for (const auto& [label, bone] : t.bone_of) by_bone[bone].insert(label);
  std::set<std::set<std::string>> out;
  for (const auto& [bone, labels] : by_bone) out.insert(labels);
  return out;
}

TEST(AutoSubject, GroupsTheMarkersAsTheTrueBones) {
  const AutoSubjectReport& r = found().report;
  // Expected groups, from the truth's layout.
  std::map<std::string, std::set<std::string>> want;
  for (const auto& [label, bone] : truth().bone_of) want[bone].insert(label);
  std::set<std::set<std::string>> want_groups, got_groups;
  for (const auto& [bone, labels] : want) want_groups.insert(labels);
  for (const auto& s : r.segments) got_groups.insert(std::set<std::string>(s.markers.begin(), s.markers.end()));
  EXPECT_EQ(got_groups, want_groups);
  EXPECT_EQ(r.segments.size(), 6u);
  EXPECT_TRUE(r.rigid.empty());
  EXPECT_TRUE(r.left_out.empty());
  // Noise free: the rigid model is exact but for the joint centre points that pose the limbs (0.10 mm).
  EXPECT_LT(r.marker_rms, 5e-4);
  EXPECT_EQ(found().subject.layout.num_markers(), truth().take.num_markers());

  // The tree: the pelvis is the root, thighs hang from it, shanks from the thighs, the prop is free.
  const AutoSegment* pel = segment_with(r, "PEL1");
  ASSERT_NE(pel, nullptr);
  EXPECT_EQ(pel->kind, "root");
  EXPECT_EQ(pel->joint, found().subject.skeleton.joint(0).name);
  for (const char* side : {"L", "R"}) {
    const AutoSegment* th = segment_with(r, std::string(side) + "TH1");
    const AutoSegment* sh = segment_with(r, std::string(side) + "SH1");
    ASSERT_NE(th, nullptr);
    ASSERT_NE(sh, nullptr);
    EXPECT_EQ(th->parent, pel->joint) << side;
    EXPECT_EQ(sh->parent, th->joint) << side;
    // Every axis turns (0.4 rad and more): three channels each.
    EXPECT_EQ(th->kind, "ball") << side;
    EXPECT_EQ(sh->kind, "ball") << side;
    // The table's "fit" of an exact joint (ExactJointFitsAreReportedNearZero checks every joint).
    EXPECT_LT(th->joint_rms, 0.002);
    EXPECT_GT(th->rotation_spread[2], 0.1);
  }
  const AutoSegment* prop = segment_with(r, "PROP1");
  ASSERT_NE(prop, nullptr);
  EXPECT_EQ(prop->kind, "free");
  EXPECT_EQ(prop->parent, pel->joint);
}

// AutoSegment::joint_rms is the centre fit's RMS (not the attachment cost, which adds the reach
// penalty): near 0 on exact data.
TEST(AutoSubject, ExactJointFitsAreReportedNearZero) {
  for (const auto& s : found().report.segments)
    if (s.kind == "ball" || s.kind == "hinge" || s.kind == "2-axis") EXPECT_LT(s.joint_rms, 5e-4) << s.joint;
}

TEST(AutoSubject, JointCentresFollowTheTrueJointsInEveryFrame) {
  const Subject& s = found().subject;
  const Truth& t = truth();
  const std::vector<Vector3d> true_joints = joint_positions(t.subject.skeleton, t.motion);
  const int nj = t.subject.skeleton.num_joints();
  int checked = 0;
  for (const auto& seg : found().report.segments) {
    if (seg.kind == "root" || seg.kind == "free") continue;
    const int j = s.skeleton.find_joint(seg.joint);
    const int tj = t.subject.skeleton.find_joint(t.bone_of.at(seg.markers[0]));
    double worst = 0.0;
    for (int f = 0; f < t.take.num_frames(); ++f)
      worst = std::max(worst, (centre_at(s, j, t.take, f) - true_joints[static_cast<std::size_t>(f * nj + tj)]).norm());
    std::printf("%s: worst centre error %.2f mm\n", seg.joint.c_str(), 1e3 * worst);
    EXPECT_LT(worst, 0.003) << seg.joint << " (true " << t.bone_of.at(seg.markers[0]) << ")";
    ++checked;
  }
  EXPECT_EQ(checked, 4);
}

TEST(AutoSubject, SolvesTheTakeSubMillimetreAndJointsMatchTheTruth) {
  const Subject& s = found().subject;
  const Truth& t = truth();
  SolveOptions o;
  o.num_threads = 2;
  const SolveResult r = solve_take(s, t.take, o);
  std::printf("noise-free solve with the found subject: %s\n", r.summary.to_string().c_str());
  EXPECT_LT(r.summary.marker_rms, 1e-3) << r.summary.to_string();
  EXPECT_EQ(r.summary.bridged_frames, 0);
  // The solved joints (FK of the found skeleton) are the true joints.
  const std::vector<Vector3d> got = joint_positions(s.skeleton, r.motion);
  const std::vector<Vector3d> want = joint_positions(t.subject.skeleton, t.motion);
  for (const auto& seg : found().report.segments) {
    if (seg.kind == "root" || seg.kind == "free") continue;
    const int j = s.skeleton.find_joint(seg.joint);
    const int tj = t.subject.skeleton.find_joint(t.bone_of.at(seg.markers[0]));
    double worst = 0.0;
    for (int f = 0; f < t.take.num_frames(); ++f)
      worst = std::max(worst, (got[static_cast<std::size_t>(f * s.skeleton.num_joints() + j)] -
                               want[static_cast<std::size_t>(f * t.subject.skeleton.num_joints() + tj)]).norm());
    EXPECT_LT(worst, 0.005) << seg.joint;
  }
}

TEST(AutoSubject, SurvivesJsonRoundTrip) {
  const Subject& s = found().subject;
  const nlohmann::json j = subject_to_json(s);
  const Subject back = subject_from_json(j, "round-trip");
  EXPECT_EQ(subject_to_json(back), j);
  ASSERT_EQ(back.skeleton.num_channels(), s.skeleton.num_channels());
  // Same markers from the same pose (a mid-range pose: every channel at the middle of its limits).
  std::vector<double> pose(static_cast<std::size_t>(s.skeleton.num_channels()), 0.0);
  for (int c = 0; c < s.skeleton.num_channels(); ++c) {
    const ChannelLimit& l = s.skeleton.channel_limit(c);
    if (l.is_limited()) pose[static_cast<std::size_t>(c)] = 0.5 * (l.lo + l.hi);
  }
  std::vector<RigidTransform> ga(static_cast<std::size_t>(s.skeleton.num_joints())), gb = ga;
  forward_kinematics(s.skeleton, pose.data(), ga.data());
  forward_kinematics(back.skeleton, pose.data(), gb.data());
  std::vector<Vector3d> xa(static_cast<std::size_t>(s.layout.num_markers())), xb = xa;
  skin_markers(s, ga.data(), xa.data());
  skin_markers(back, gb.data(), xb.data());
  for (std::size_t i = 0; i < xa.size(); ++i) EXPECT_EQ(xa[i], xb[i]) << i;
}

TEST(AutoSubject, HingeKneeIsAHingeWithItsCentreOnTheAxis) {
  const Truth t = make_truth(/*knee_hinge=*/true, 600);
  const AutoSubject a = build_auto_subject(t.take);
  const std::vector<RigidTransform> g = forward_kinematics(t.subject.skeleton, t.motion);
  const int nj = t.subject.skeleton.num_joints();
  for (const char* side : {"L", "R"}) {
    const AutoSegment* sh = segment_with(a.report, std::string(side) + "SH1");
    ASSERT_NE(sh, nullptr);
    EXPECT_EQ(sh->kind, "hinge") << side;
    EXPECT_EQ(std::set<std::string>(sh->markers.begin(), sh->markers.end()),
              (std::set<std::string>{std::string(side) + "SH1", std::string(side) + "SH2", std::string(side) + "SH3"}));
    // A hinge fixes its centre only up to the axis: the found centre lies on the true knee axis.
    const int j = a.subject.skeleton.find_joint(sh->joint);
    const int tj = t.subject.skeleton.find_joint(side[0] == 'L' ? "lknee" : "rknee");
    double worst = 0.0;
    for (int f = 0; f < t.take.num_frames(); f += 7) {
      const RigidTransform& k = g[static_cast<std::size_t>(f * nj + tj)];
      const Vector3d axis = k.rotation.col(0), d = centre_at(a.subject, j, t.take, f) - k.translation;
      worst = std::max(worst, (d - d.dot(axis) * axis).norm());
    }
    EXPECT_LT(worst, 0.003) << side;
  }
}

TEST(AutoSubject, NoiseGapsAndAPropNearTheBody) {
  // 1 mm noise per coordinate, 10 % of the samples missing at random, the prop 30 cm from the pelvis.
  Truth t = make_truth(false, 800, Vector3d(0.3, 0.1, 0.1));
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.001);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  MarkerTake take = t.take;
  for (int f = 0; f < take.num_frames(); ++f)
    for (int m = 0; m < take.num_markers(); ++m) {
      take.position(f, m) += Vector3d(noise(rng), noise(rng), noise(rng));
      if (u(rng) < 0.1) take.set_valid(f, m, false);
    }
  const AutoSubject a = build_auto_subject(take);
  EXPECT_EQ(groups_of(a.report), true_groups(t));
  const AutoSegment* prop = segment_with(a.report, "PROP1");
  ASSERT_NE(prop, nullptr);
  EXPECT_EQ(prop->kind, "free");
  // Joint centres within a centimetre (noise-free positions of the markers, so that only the model's
  // error counts), the solve near the noise (sqrt(3) mm for 1 mm per coordinate).
  const std::vector<Vector3d> true_joints = joint_positions(t.subject.skeleton, t.motion);
  const int nj = t.subject.skeleton.num_joints();
  for (const auto& seg : a.report.segments) {
    if (seg.kind == "root" || seg.kind == "free") continue;
    const int j = a.subject.skeleton.find_joint(seg.joint);
    const int tj = t.subject.skeleton.find_joint(t.bone_of.at(seg.markers[0]));
    double worst = 0.0;
    for (int f = 0; f < t.take.num_frames(); f += 5)
      worst = std::max(worst, (centre_at(a.subject, j, t.take, f) - true_joints[static_cast<std::size_t>(f * nj + tj)]).norm());
    EXPECT_LT(worst, 0.01) << seg.joint;
  }
  SolveOptions o;
  o.num_threads = 2;
  const SolveResult r = solve_take(a.subject, take, o);
  std::printf("noisy solve with the found subject: %s\n", r.summary.to_string().c_str());
  EXPECT_LT(r.summary.marker_rms, 0.0025) << r.summary.to_string();
}

TEST(AutoSubject, LeavesOutRareMarkersAndKeepsTheMostSeenOfADuplicateLabel) {
  const Truth& t = truth();
  const int nf = t.take.num_frames(), nm = t.take.num_markers();
  MarkerTake take(nf, nm + 2);
  take.rate = t.take.rate;
  take.labels = t.take.labels;
  take.labels.push_back("RARE");    // on the pelvis, seen in 2 % of the frames
  take.labels.push_back("b:LTH2");  // the label LTH2 again, seen in half the frames, somewhere else
  const int lth2 = t.take.find_marker("LTH2"), pel1 = t.take.find_marker("PEL1");
  for (int f = 0; f < nf; ++f) {
    for (int m = 0; m < nm; ++m) take.set(f, m, t.take.position(f, m));
    if (f % 50 == 0) take.set(f, nm, t.take.position(f, pel1) + Vector3d(0, 0, 0.05));
    if (f % 2 == 0) take.set(f, nm + 1, t.take.position(f, lth2) + Vector3d(0.3 * std::sin(0.1 * f), 0.2, 0));
  }
  const AutoSubject a = build_auto_subject(take);
  ASSERT_EQ(a.report.left_out.size(), 2u);
  std::string all;
  for (const auto& l : a.report.left_out) all += l + "\n";
  EXPECT_NE(all.find("RARE: seen in 2%"), std::string::npos) << all;
  EXPECT_NE(all.find("b:LTH2 (point " + std::to_string(nm + 2) + ")"), std::string::npos) << all;
  EXPECT_NE(all.find("also point " + std::to_string(lth2 + 1)), std::string::npos) << all;
  // LTH2 is the clean column: still on the thigh with LTH1 and LTH3, once in the layout.
  EXPECT_EQ(a.subject.layout.num_markers(), nm);
  const AutoSegment* th = segment_with(a.report, "LTH2");
  ASSERT_NE(th, nullptr);
  EXPECT_EQ(std::set<std::string>(th->markers.begin(), th->markers.end()), (std::set<std::string>{"LTH1", "LTH2", "LTH3"}));
  EXPECT_EQ(segment_with(a.report, "RARE"), nullptr);
  EXPECT_EQ(segment_with(a.report, "b:LTH2"), nullptr);
}

TEST(AutoSubject, NoRigidGroupIsAnError) {
  // Three markers that each move on their own.
  MarkerTake take(300, 3);
  take.rate = 100;
  take.labels = {"A", "B", "C"};
  for (int f = 0; f < 300; ++f)
    for (int m = 0; m < 3; ++m) {
      const double t = 0.01 * f * (1.0 + 0.6 * m);
      take.set(f, m, Vector3d(0.5 * m + 0.3 * std::sin(t), 0.2 * std::cos(1.7 * t + m), 1.0 + 0.25 * std::sin(2.9 * t)));
    }
  try {
    build_auto_subject(take);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no rigid group of 3 markers"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("among the 3 usable markers"), std::string::npos) << e.what();
  }
  // Two markers only, and an empty take.
  MarkerTake two(300, 2);
  two.labels = {"A", "B"};
  for (int f = 0; f < 300; ++f) two.set(f, 0, Vector3d(0, 0, 1)), two.set(f, 1, Vector3d(0.1, 0, 1));
  try {
    build_auto_subject(two);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("only 2 markers"), std::string::npos) << e.what();
  }
  EXPECT_THROW(build_auto_subject(MarkerTake()), Error);
}

TEST(AutoSubject, RefusesInvalidOptions) {
  EXPECT_NO_THROW(AutoSubjectOptions{}.validate());
  auto refused = [](auto change, const std::string& name) {
    AutoSubjectOptions o;
    change(o);
    try {
      o.validate();
      ADD_FAILURE() << name << " accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  refused([](AutoSubjectOptions& o) { o.sample_frames = 5; }, "sample_frames");
  refused([](AutoSubjectOptions& o) { o.min_visible_fraction = 1.5; }, "min_visible_fraction");
  refused([](AutoSubjectOptions& o) { o.min_visible_fraction = std::nan(""); }, "min_visible_fraction");
  refused([](AutoSubjectOptions& o) { o.min_pair_frames = 2; }, "min_pair_frames");
  refused([](AutoSubjectOptions& o) { o.rigid_spread = 0.0; }, "rigid_spread");
  refused([](AutoSubjectOptions& o) { o.max_joint_rms = -0.01; }, "max_joint_rms");
  refused([](AutoSubjectOptions& o) { o.min_bone_length = std::numeric_limits<double>::infinity(); }, "min_bone_length");
  refused([](AutoSubjectOptions& o) { o.limit_margin = std::nan(""); }, "limit_margin");
  // And build_auto_subject checks them first.
  AutoSubjectOptions bad;
  bad.pose_max_rms = 0.0;
  EXPECT_THROW(build_auto_subject(truth().take, bad), Error);
}

// Real takes: whole files, timed (skipped under the sanitizers).
const AutoSegment* segment_named(const AutoSubjectReport& r, const std::string& label, std::string& all) {
  all.clear();
  for (const auto& s : r.segments) {
    all += s.joint + ":";
    for (const auto& m : s.markers) all += " " + m;
    all += "\n";
  }
  return segment_with(r, label);
}

TEST(AutoSubjectRealSlow, Cmu0101HeadFeetAndTrunk) {
  KINREPAIR_REQUIRE_DATA();
  const MarkerTake take = read_marker_take(testing::data_file("takes/cmu-01_01/01_01.c3d"));
  const auto t0 = std::chrono::steady_clock::now();
  const AutoSubject a = build_auto_subject(take);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(seconds, 2.0);
  std::string all;
  // The four head markers share a segment (RFHD swaps in about 5 % of the frames: the trimmed rigidity
  // figures must keep it).
  const AutoSegment* head = segment_named(a.report, "LFHD", all);
  ASSERT_NE(head, nullptr);
  for (const char* m : {"RFHD", "LBHD", "RBHD"}) EXPECT_EQ(segment_with(a.report, m), head) << m << "\n" << all;
  // Each foot (heel, toe, fifth metatarsal) is one segment.
  for (const char* side : {"L", "R"}) {
    const std::string s = side;
    const AutoSegment* foot = segment_with(a.report, s + "HEE");
    ASSERT_NE(foot, nullptr);
    EXPECT_EQ(segment_with(a.report, s + "TOE"), foot) << all;
    EXPECT_EQ(segment_with(a.report, s + "MT5"), foot) << all;
    EXPECT_NE(foot->kind, "root");
    EXPECT_NE(foot->kind, "free");
  }
  // The root: 3+ markers of the pelvis and trunk.
  const std::set<std::string> trunk = {"LFWT", "RFWT", "LBWT", "RBWT", "C7",   "T10",  "CLAV",
                                       "STRN", "RBAC", "LSHO", "RSHO"};
  ASSERT_FALSE(a.report.segments.empty());
  const AutoSegment& root = a.report.segments[0];
  EXPECT_EQ(root.kind, "root");
  EXPECT_GE(root.markers.size(), 3u);
  for (const auto& m : root.markers) EXPECT_TRUE(trunk.count(m)) << m << " on the root\n" << all;
  // No free bodies in a body.
  for (const auto& s : a.report.segments) EXPECT_NE(s.kind, "free") << s.joint;
  // Each arm: the elbow marker (on the elbow's axis, rigid with both bones) poses the upper arm with its
  // one other marker, and the forearm hangs from it (share_axis_markers).
  for (const char* side : {"L", "R"}) {
    const std::string s = side;
    const AutoSegment* upper = segment_with(a.report, s + "UPA");
    const AutoSegment* fore = segment_with(a.report, s + "WRA");
    ASSERT_NE(upper, nullptr);
    ASSERT_NE(fore, nullptr);
    EXPECT_EQ(segment_with(a.report, s + "ELB"), upper) << all;
    EXPECT_EQ(fore->parent, upper->joint) << all;
  }
  // Without the rule the right elbow marker rides with the forearm (the right elbow bends little in this
  // walk), the upper arm keeps one marker and the forearm hangs from the trunk.
  AutoSubjectOptions no_sharing;
  no_sharing.share_axis_markers = false;
  const AutoSubject b = build_auto_subject(take, no_sharing);
  EXPECT_EQ(segment_with(b.report, "RELB"), segment_with(b.report, "RWRA"));
}

TEST(AutoSubjectRealSlow, QualisysClustersAreSegmentsAndThePelvisIsTheRoot) {
  KINREPAIR_REQUIRE_DATA();
  const MarkerTake take = read_marker_take(testing::data_file("c3d/c3dorg-sample26/Walking_Hybrid_1_1.c3d"));
  const auto t0 = std::chrono::steady_clock::now();
  const AutoSubject a = build_auto_subject(take);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 2.0);
  std::string all;
  for (const char* cluster : {"R_THIGH", "L_THIGH", "R_SHANK", "L_SHANK"}) {
    std::set<std::string> want;
    for (int i = 1; i <= 4; ++i) want.insert(std::string(cluster) + "_" + std::to_string(i));
    const AutoSegment* s = segment_named(a.report, std::string(cluster) + "_1", all);
    ASSERT_NE(s, nullptr) << cluster;
    EXPECT_EQ(std::set<std::string>(s->markers.begin(), s->markers.end()), want) << all;
  }
  const AutoSegment& root = a.report.segments.at(0);
  EXPECT_EQ(root.kind, "root");
  EXPECT_EQ(std::set<std::string>(root.markers.begin(), root.markers.end()),
            (std::set<std::string>{"R_ASIS", "L_ASIS", "SACRUM"}))
      << all;
  // Thighs on the pelvis, shanks on their thighs.
  for (const char* side : {"R", "L"}) {
    const std::string s = side;
    const AutoSegment* th = segment_with(a.report, s + "_THIGH_1");
    const AutoSegment* sh = segment_with(a.report, s + "_SHANK_1");
    EXPECT_EQ(th->parent, root.joint) << all;
    EXPECT_EQ(sh->parent, th->joint) << all;
  }
  // The solve of the take with it (measured: marker RMS 6.1 mm, 15 of 672 frames bridged; the bound leaves headroom).
  SolveOptions o;
  o.num_threads = 2;
  const SolveResult r = solve_take(a.subject, take, o);
  RecordProperty("solve_rms_mm", std::to_string(1e3 * r.summary.marker_rms));
  std::printf("Walking_Hybrid_1_1 auto-subject solve: %s\n", r.summary.to_string().c_str());
  EXPECT_LT(r.summary.marker_rms, 0.010) << r.summary.to_string();
}

}  // namespace
}  // namespace kinrepair
