#include "kinrepair/solve/solver.h"

#include <cstring>
#include <functional>
#include <numbers>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/error.h"
#include "kinrepair/io/asf_amc.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/skeleton/euler.h"
#include "kinrepair/skeleton/forward_kinematics.h"
#include "kinrepair/subject/skinning.h"
#include "test_support.h"

namespace kinrepair {
namespace {

constexpr double kPi = std::numbers::pi;

// Three markers on every joint that has channels (non-collinear offsets of about one bone length), so
// that every channel is determined; a few two-joint blended markers on top.
MarkerLayout dense_layout(const Skeleton& sk, std::uint32_t seed, bool blended) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  MarkerLayout layout;
  for (int j = 0; j < sk.num_joints(); ++j) {
    if (sk.joint(j).num_channels() == 0) continue;
    double len = 0.0;
    for (int c : sk.children(j)) len = std::max(len, sk.joint(c).offset.norm());
    if (sk.joint(j).end_site) len = std::max(len, sk.joint(j).end_site->norm());
    if (len == 0.0) len = 1.0;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d off = len * Eigen::Vector3d(u(rng), u(rng), u(rng));
      layout.markers.push_back({sk.joint(j).name + std::to_string(k), {{j, 1.0, off}}});
    }
    if (blended && sk.joint(j).parent > 0) {
      layout.markers.push_back({sk.joint(j).name + "_blend",
                                {{sk.joint(j).parent, 0.3, len * Eigen::Vector3d(u(rng), u(rng), u(rng))},
                                 {j, 0.7, len * Eigen::Vector3d(u(rng), u(rng), u(rng))}}});
    }
  }
  return layout;
}

// A small humanoid: root (6), spine with a pre-rotation (3), head (2), arm (3) + elbow (1, limited),
// leg (3) + knee (1, limited). Lengths in centimetres.
Skeleton small_humanoid() {
  auto joint = [](const char* name, int parent, Eigen::Vector3d off, std::vector<Dof> ch,
                  std::vector<ChannelLimit> lim = {}) {
    Joint j;
    j.name = name;
    j.parent = parent;
    j.offset = off;
    j.channels = std::move(ch);
    j.limits = std::move(lim);
    return j;
  };
  using D = Dof;
  std::vector<Joint> js;
  js.push_back(joint("root", -1, {0, 0, 0}, {D::kTx, D::kTy, D::kTz, D::kRz, D::kRy, D::kRx}));
  js.push_back(joint("spine", 0, {0, 10, 0}, {D::kRx, D::kRy, D::kRz}, {{-0.8, 0.8}, {-0.8, 0.8}, {-0.8, 0.8}}));
  js.back().pre_rotation = axis_rotation(Axis::kX, 0.2);
  js.back().post_rotation = js.back().pre_rotation.transpose();
  js.push_back(joint("head", 1, {0, 40, 0}, {D::kRx, D::kRy}));
  js.back().end_site = Eigen::Vector3d(0, 20, 0);
  js.push_back(joint("arm", 1, {20, 35, 0}, {D::kRz, D::kRx, D::kRy}));
  js.push_back(joint("elbow", 3, {30, 0, 0}, {D::kRy}, {{0.0, 2.5}}));
  js.back().end_site = Eigen::Vector3d(25, 0, 0);
  js.push_back(joint("leg", 0, {10, -5, 0}, {D::kRx, D::kRy, D::kRz}));
  js.push_back(joint("knee", 5, {0, -45, 0}, {D::kRx}, {{-2.6, 0.0}}));
  js.back().end_site = Eigen::Vector3d(0, -45, 0);
  return Skeleton(js, 0.01);
}

Subject make_subject(Skeleton sk, std::uint32_t seed, bool blended) {
  Subject s;
  s.skeleton = std::move(sk);
  s.layout = dense_layout(s.skeleton, seed, blended);
  s.lab.scale = s.skeleton.metres_per_unit();
  s.lab.rotation = y_up_to_z_up();
  s.lab.translation = {0.3, -0.2, 0.0};
  s.validate();
  return s;
}

// A random pose: each channel uniform within its limits (or +-range when unlimited), root translation
// within +-50 units.
std::vector<double> random_pose(const Skeleton& sk, std::mt19937& rng, double range) {
  std::vector<double> q(static_cast<std::size_t>(sk.num_channels()));
  for (int c = 0; c < sk.num_channels(); ++c) {
    const ChannelLimit& l = sk.channel_limit(c);
    const double r = is_translation(sk.channel_dof(c)) ? 50.0 : range;
    const double lo = std::max(l.lo, -r), hi = std::min(l.hi, r);
    q[static_cast<std::size_t>(c)] = std::uniform_real_distribution<double>(lo, hi)(rng);
  }
  return q;
}

std::vector<Eigen::Vector3d> skin(const Subject& s, const std::vector<double>& q) {
  std::vector<RigidTransform> g(static_cast<std::size_t>(s.skeleton.num_joints()));
  forward_kinematics(s.skeleton, q.data(), g.data());
  std::vector<Eigen::Vector3d> x(static_cast<std::size_t>(s.layout.num_markers()));
  skin_markers(s, g.data(), x.data());
  return x;
}

Skeleton cmu_skeleton() { return read_asf(testing::data_file("takes/cmu-135_02/135.asf")).skeleton; }

// Checks the analytic Jacobian against central differences of the skinned lab positions.
void expect_jacobian_matches_differences(const Subject& s, const std::vector<double>& q) {
  SolveWorkspace ws(s);
  Eigen::MatrixXd j;
  ws.marker_jacobian(q, j);
  ASSERT_EQ(j.rows(), 3 * s.layout.num_markers());
  ASSERT_EQ(j.cols(), s.skeleton.num_channels());
  const double h = 1e-6;
  double worst = 0.0;
  for (int c = 0; c < s.skeleton.num_channels(); ++c) {
    std::vector<double> qp = q, qm = q;
    qp[static_cast<std::size_t>(c)] += h;
    qm[static_cast<std::size_t>(c)] -= h;
    const auto xp = skin(s, qp), xm = skin(s, qm);
    for (int m = 0; m < s.layout.num_markers(); ++m) {
      const Eigen::Vector3d fd = (xp[static_cast<std::size_t>(m)] - xm[static_cast<std::size_t>(m)]) / (2 * h);
      const Eigen::Vector3d an = j.block<3, 1>(3 * m, c);
      worst = std::max(worst, (fd - an).norm());
      EXPECT_LT((fd - an).norm(), 1e-7 * (1.0 + fd.norm())) << "marker " << m << " channel " << c;
    }
  }
  // The columns are not all trivially zero.
  EXPECT_GT(j.norm(), 1e-3);
}

TEST(SolveJacobian, MatchesFiniteDifferencesOnTheCmuSkeleton) {
  KINREPAIR_REQUIRE_DATA();
  const Subject s = make_subject(cmu_skeleton(), 7, true);
  std::mt19937 rng(3);
  expect_jacobian_matches_differences(s, random_pose(s.skeleton, rng, 1.0));
}

TEST(SolveJacobian, MatchesFiniteDifferencesWithPreRotationsAndBlends) {
  const Subject s = make_subject(small_humanoid(), 11, true);
  std::mt19937 rng(5);
  expect_jacobian_matches_differences(s, random_pose(s.skeleton, rng, 1.5));
}

TEST(SolveJacobian, OffsetJacobianMatchesFiniteDifferences) {
  Subject s = make_subject(small_humanoid(), 13, true);
  std::mt19937 rng(2);
  const auto q = random_pose(s.skeleton, rng, 1.0);
  std::vector<RigidTransform> g(static_cast<std::size_t>(s.skeleton.num_joints()));
  forward_kinematics(s.skeleton, q.data(), g.data());
  const int m = s.layout.num_markers() - 1;  // a blended marker
  ASSERT_EQ(s.layout.markers[static_cast<std::size_t>(m)].attachments.size(), 2u);
  const Eigen::Matrix3d an = attachment_offset_jacobian(s, g.data(), m, 1);
  for (int k = 0; k < 3; ++k) {
    Subject sp = s, sm = s;
    sp.layout.markers[static_cast<std::size_t>(m)].attachments[1].offset[k] += 1e-4;
    sm.layout.markers[static_cast<std::size_t>(m)].attachments[1].offset[k] -= 1e-4;
    const Eigen::Vector3d fd = (skin(sp, q)[static_cast<std::size_t>(m)] - skin(sm, q)[static_cast<std::size_t>(m)]) / 2e-4;
    EXPECT_LT((fd - an.col(k)).norm(), 1e-9) << k;
  }
}

TEST(SolveWorkspace, EvaluateMatchesForwardKinematicsAndSkinning) {
  const Subject s = make_subject(small_humanoid(), 17, true);
  std::mt19937 rng(9);
  const auto q = random_pose(s.skeleton, rng, 1.0);
  SolveWorkspace ws(s);
  ws.evaluate(q);
  std::vector<RigidTransform> g(static_cast<std::size_t>(s.skeleton.num_joints()));
  forward_kinematics(s.skeleton, q.data(), g.data());
  for (int j = 0; j < s.skeleton.num_joints(); ++j) {
    EXPECT_TRUE(ws.globals()[j].rotation.isApprox(g[static_cast<std::size_t>(j)].rotation, 1e-12));
    EXPECT_TRUE(ws.globals()[j].translation.isApprox(g[static_cast<std::size_t>(j)].translation, 1e-12));
  }
  const auto x = skin(s, q);
  for (int m = 0; m < s.layout.num_markers(); ++m)
    EXPECT_TRUE(ws.markers_lab()[m].isApprox(x[static_cast<std::size_t>(m)], 1e-12));
}

// Solves synthetic markers of a known pose from a perturbed start.
void expect_recovers_pose(const Subject& s, std::uint32_t seed, double range, double perturbation) {
  std::mt19937 rng(seed);
  const auto truth = random_pose(s.skeleton, rng, range);
  const auto x = skin(s, truth);
  std::vector<std::uint8_t> valid(x.size(), 1);
  std::vector<double> start = truth;
  std::normal_distribution<double> n(0.0, perturbation);
  for (int c = 0; c < s.skeleton.num_channels(); ++c)
    start[static_cast<std::size_t>(c)] += is_translation(s.skeleton.channel_dof(c)) ? 5.0 * n(rng) : n(rng);
  SolveOptions o;
  o.max_iterations = 100;
  o.step_tolerance = 1e-10;
  SolveWorkspace ws(s, o);
  std::vector<double> q(start.size());
  const FrameSolve r = solve_frame(s, x, valid, start, q, o, ws);
  EXPECT_TRUE(r.solved);
  EXPECT_TRUE(r.converged);
  EXPECT_LT(r.rms, 1e-8);
  EXPECT_EQ(r.valid_markers, s.layout.num_markers());
  for (std::size_t c = 0; c < q.size(); ++c) EXPECT_NEAR(q[c], truth[c], 1e-6) << "channel " << c;
}

TEST(SolveFrame, RecoversAKnownPose) {
  const Subject s = make_subject(small_humanoid(), 19, true);
  for (std::uint32_t seed = 1; seed <= 5; ++seed) expect_recovers_pose(s, seed, 1.2, 0.15);
}

TEST(SolveFrame, RecoversAKnownPoseOnTheCmuSkeleton) {
  KINREPAIR_REQUIRE_DATA();
  const Subject s = make_subject(cmu_skeleton(), 23, false);
  for (std::uint32_t seed = 1; seed <= 3; ++seed) expect_recovers_pose(s, seed, 0.7, 0.1);
}

TEST(SolveFrame, MissingMarkersDropOut) {
  const Subject s = make_subject(small_humanoid(), 29, false);
  std::mt19937 rng(4);
  const auto truth = random_pose(s.skeleton, rng, 1.0);
  auto x = skin(s, truth);
  std::vector<std::uint8_t> valid(x.size(), 1);
  // One of the three markers of every joint is missing and holds garbage.
  for (std::size_t m = 0; m < x.size(); m += 3) {
    valid[m] = 0;
    x[m] = Eigen::Vector3d(1e3, -1e3, 1e3);
  }
  SolveOptions o;
  o.max_iterations = 100;
  o.step_tolerance = 1e-10;
  SolveWorkspace ws(s, o);
  std::vector<double> q(truth.size());
  std::vector<double> start = truth;
  for (double& v : start) v += 0.05;
  const FrameSolve r = solve_frame(s, x, valid, start, q, o, ws);
  EXPECT_TRUE(r.solved);
  EXPECT_EQ(r.valid_markers, static_cast<int>(x.size()) - static_cast<int>((x.size() + 2) / 3));
  EXPECT_LT(r.rms, 1e-8);
  for (std::size_t c = 0; c < q.size(); ++c) EXPECT_NEAR(q[c], truth[c], 1e-5) << c;
  // Too few markers: not solved, initial returned (clamped).
  std::fill(valid.begin(), valid.end(), 0);
  valid[1] = valid[2] = 1;
  const FrameSolve none = solve_frame(s, x, valid, start, q, o, ws);
  EXPECT_FALSE(none.solved);
  EXPECT_EQ(none.iterations, 0);
  EXPECT_EQ(none.valid_markers, 2);
  for (int c = 0; c < s.skeleton.num_channels(); ++c) {
    const ChannelLimit& l = s.skeleton.channel_limit(c);
    EXPECT_EQ(q[static_cast<std::size_t>(c)], std::clamp(start[static_cast<std::size_t>(c)], l.lo, l.hi));
  }
}

TEST(SolveFrame, LimitsAreRespected) {
  const Subject s = make_subject(small_humanoid(), 31, false);
  const int elbow = s.skeleton.joint(s.skeleton.find_joint("elbow")).first_channel;
  const int knee = s.skeleton.joint(s.skeleton.find_joint("knee")).first_channel;
  std::vector<double> pose(static_cast<std::size_t>(s.skeleton.num_channels()), 0.0);
  pose[static_cast<std::size_t>(elbow)] = -0.6;  // beyond its lower limit 0
  pose[static_cast<std::size_t>(knee)] = 0.5;    // beyond its upper limit 0
  const auto x = skin(s, pose);
  std::vector<std::uint8_t> valid(x.size(), 1);
  std::vector<double> start(pose.size(), 0.0);
  start[static_cast<std::size_t>(elbow)] = 1.0;
  start[static_cast<std::size_t>(knee)] = -1.0;
  SolveOptions o;
  o.max_iterations = 100;
  SolveWorkspace ws(s, o);
  std::vector<double> q(pose.size());
  const FrameSolve r = solve_frame(s, x, valid, start, q, o, ws);
  EXPECT_TRUE(r.solved);
  for (int c = 0; c < s.skeleton.num_channels(); ++c) {
    EXPECT_GE(q[static_cast<std::size_t>(c)], s.skeleton.channel_limit(c).lo);
    EXPECT_LE(q[static_cast<std::size_t>(c)], s.skeleton.channel_limit(c).hi);
  }
  // The limited channels end on their bounds, the rest of the pose is still right.
  EXPECT_EQ(q[static_cast<std::size_t>(elbow)], 0.0);
  EXPECT_EQ(q[static_cast<std::size_t>(knee)], 0.0);
  EXPECT_NEAR(q[0], 0.0, 0.5);  // units: cm
  EXPECT_GT(r.rms, 1e-3);  // the markers of the forearm and shin cannot be reached
}

TEST(SolveFrame, FrozenChannelsKeepTheirValues) {
  const Subject s = make_subject(small_humanoid(), 37, false);
  std::mt19937 rng(6);
  const auto truth = random_pose(s.skeleton, rng, 0.8);
  const auto x = skin(s, truth);
  std::vector<std::uint8_t> valid(x.size(), 1);
  SolveOptions o;
  o.max_iterations = 100;
  const int head = s.skeleton.joint(s.skeleton.find_joint("head")).first_channel;
  o.frozen_channels = {head, head + 1};
  SolveWorkspace ws(s, o);
  std::vector<double> start = truth;
  start[static_cast<std::size_t>(head)] += 0.3;
  start[3] += 0.1;
  std::vector<double> q(truth.size());
  solve_frame(s, x, valid, start, q, o, ws);
  EXPECT_EQ(q[static_cast<std::size_t>(head)], start[static_cast<std::size_t>(head)]);
  EXPECT_EQ(q[static_cast<std::size_t>(head) + 1], start[static_cast<std::size_t>(head) + 1]);
  // A workspace built without them is refused.
  SolveWorkspace plain(s);
  EXPECT_THROW(solve_frame(s, x, valid, start, q, o, plain), Error);
  o.frozen_channels = {s.skeleton.num_channels()};
  EXPECT_THROW(SolveWorkspace(s, o), Error);
}

TEST(SolveFrame, RobustLossResistsASpikedMarker) {
  const Subject s = make_subject(small_humanoid(), 41, false);
  std::mt19937 rng(8);
  const auto truth = random_pose(s.skeleton, rng, 0.8);
  auto x = skin(s, truth);
  x[4] += Eigen::Vector3d(0.3, -0.2, 0.25);  // a 45 cm spike on one spine marker
  std::vector<std::uint8_t> valid(x.size(), 1);
  auto error_of = [&](RobustLoss loss) {
    SolveOptions o;
    o.max_iterations = 200;
    o.loss = loss;
    o.loss_scale = 0.01;
    SolveWorkspace ws(s, o);
    std::vector<double> q(truth.size());
    solve_frame(s, x, valid, truth, q, o, ws);
    // Error of the other markers against the truth.
    const auto y = skin(s, q), t = skin(s, truth);
    double worst = 0.0;
    for (std::size_t m = 0; m < y.size(); ++m)
      if (m != 4) worst = std::max(worst, (y[m] - t[m]).norm());
    return worst;
  };
  const double plain = error_of(RobustLoss::kNone);
  const double huber = error_of(RobustLoss::kHuber);
  const double cauchy = error_of(RobustLoss::kCauchy);
  EXPECT_GT(plain, 0.01);  // the ordinary solve is pulled by the spike
  EXPECT_LT(huber, 0.5 * plain);
  EXPECT_LT(cauchy, 0.1 * plain);
}

TEST(SolveFrame, SmoothnessPullsTowardThePrior) {
  const Subject s = make_subject(small_humanoid(), 43, false);
  std::mt19937 rng(10);
  const auto truth = random_pose(s.skeleton, rng, 0.8);
  const auto x = skin(s, truth);
  std::vector<std::uint8_t> valid(x.size(), 1);
  std::vector<double> prior = truth;
  for (double& v : prior) v += 0.1;
  auto distance_to_prior = [&](double weight) {
    SolveOptions o;
    o.max_iterations = 100;
    o.smoothness_weight = weight;
    SolveWorkspace ws(s, o);
    std::vector<double> q(truth.size());
    solve_frame(s, x, valid, prior, q, o, ws);
    // In the units of the term: radians, and metres for translations.
    double d = 0.0;
    for (int c = 0; c < s.skeleton.num_channels(); ++c) {
      const double k = is_translation(s.skeleton.channel_dof(c)) ? s.lab.scale : 1.0;
      const double e = k * (q[static_cast<std::size_t>(c)] - prior[static_cast<std::size_t>(c)]);
      d += e * e;
    }
    return std::sqrt(d);
  };
  const double free = distance_to_prior(0.0), some = distance_to_prior(1.0), pulled = distance_to_prior(10.0);
  EXPECT_GT(free, 0.3);  // the truth is 0.1 rad away in each of 16 rotation channels
  EXPECT_LT(some, free);
  EXPECT_LT(pulled, 0.5 * some);
}

TEST(SolveFrame, RejectsWrongSizesAndOptions) {
  const Subject s = make_subject(small_humanoid(), 47, false);
  SolveWorkspace ws(s);
  std::vector<Eigen::Vector3d> x(static_cast<std::size_t>(s.layout.num_markers()), Eigen::Vector3d::Zero());
  std::vector<std::uint8_t> valid(x.size(), 1);
  std::vector<double> q(static_cast<std::size_t>(s.skeleton.num_channels()), 0.0);
  SolveOptions o;
  std::vector<double> short_q(q.size() - 1);
  EXPECT_THROW(solve_frame(s, x, valid, short_q, q, o, ws), Error);
  std::vector<std::uint8_t> short_valid(valid.size() - 1);
  EXPECT_THROW(solve_frame(s, x, short_valid, q, q, o, ws), Error);
  const Subject other = s;
  EXPECT_THROW(solve_frame(other, x, valid, q, q, o, ws), Error);
  o.marker_weights = {1.0};
  EXPECT_THROW(solve_frame(s, x, valid, q, q, o, ws), Error);
  for (auto bad : std::vector<std::function<void(SolveOptions&)>>{
           [](SolveOptions& p) { p.max_iterations = 0; }, [](SolveOptions& p) { p.step_tolerance = -1; },
           [](SolveOptions& p) { p.loss = RobustLoss::kHuber, p.loss_scale = 0; },
           [](SolveOptions& p) { p.chunk_frames = 0; }, [](SolveOptions& p) { p.marker_weights = {-1.0}; },
           [](SolveOptions& p) { p.smoothness_weight = std::nan(""); }}) {
    SolveOptions p;
    bad(p);
    EXPECT_THROW(p.validate(), Error);
  }
  EXPECT_NO_THROW(SolveOptions().validate());
}

// A synthetic take: a smooth random walk through poses within the limits.
MarkerTake synthetic_take(const Subject& s, int frames, std::uint32_t seed, Motion* truth_out) {
  std::mt19937 rng(seed);
  const int nc = s.skeleton.num_channels();
  Motion m(frames, nc, 1.0 / 120.0);
  auto a = random_pose(s.skeleton, rng, 0.8), b = random_pose(s.skeleton, rng, 0.8);
  for (int f = 0; f < frames; ++f) {
    const double u = 0.5 - 0.5 * std::cos(kPi * f / std::max(1, frames - 1));
    for (int c = 0; c < nc; ++c) m.at(f, c) = (1 - u) * a[static_cast<std::size_t>(c)] + u * b[static_cast<std::size_t>(c)];
  }
  if (truth_out) *truth_out = m;
  return skin_markers(s, m);
}

TEST(SolveTake, RecoversASyntheticTakeAndBridgesEmptyFrames) {
  const Subject s = make_subject(small_humanoid(), 53, false);
  Motion truth;
  MarkerTake take = synthetic_take(s, 200, 3, &truth);
  // Frames 50..52 lose every marker; frame 120 keeps only two.
  for (int f = 50; f <= 52; ++f)
    for (int m = 0; m < take.num_markers(); ++m) take.set_valid(f, m, false);
  for (int m = 2; m < take.num_markers(); ++m) take.set_valid(120, m, false);
  SolveOptions o;
  o.chunk_frames = 64;
  o.step_tolerance = 1e-9;
  const SolveResult r = solve_take(s, take, o);
  ASSERT_EQ(r.motion.num_frames, 200);
  EXPECT_EQ(r.summary.frames, 200);
  EXPECT_EQ(r.summary.bridged_frames, 4);
  for (int f : {50, 51, 52, 120}) EXPECT_TRUE(r.flags[static_cast<std::size_t>(f)] & kFrameBridged) << f;
  // Chunk 0 starts cold at frame 0; later chunks start cold in their warm-up frames (not reported).
  int cold = 0;
  for (std::uint8_t f : r.flags) cold += (f & kFrameColdStart) ? 1 : 0;
  EXPECT_TRUE(r.flags[0] & kFrameColdStart);
  EXPECT_EQ(cold, 1);
  EXPECT_LT(r.summary.marker_rms, 1e-4);
  EXPECT_GT(r.summary.mean_iterations, 0.0);
  // Solved frames match the truth; bridged frames are the linear interpolation of their neighbours.
  for (int f = 0; f < 200; ++f) {
    if (r.flags[static_cast<std::size_t>(f)] & kFrameBridged) continue;
    for (int c = 0; c < truth.num_channels; ++c) ASSERT_NEAR(r.motion.at(f, c), truth.at(f, c), 1e-5) << f << " " << c;
  }
  for (int c = 0; c < truth.num_channels; ++c) {
    EXPECT_NEAR(r.motion.at(51, c), 0.5 * (r.motion.at(49, c) + r.motion.at(53, c)), 1e-12);
    EXPECT_NEAR(r.motion.at(120, c), 0.5 * (r.motion.at(119, c) + r.motion.at(121, c)), 1e-12);
  }
  EXPECT_EQ(r.rms[50], 0.0);
  EXPECT_FALSE(r.summary.to_string().empty());
}

TEST(SolveTake, IsBitIdenticalForAnyThreadCount) {
  const Subject s = make_subject(small_humanoid(), 59, true);
  MarkerTake take = synthetic_take(s, 300, 5, nullptr);
  // Some noise and gaps, so that the iterations differ from frame to frame.
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 0.002);
  for (int f = 0; f < take.num_frames(); ++f)
    for (int m = 0; m < take.num_markers(); ++m) {
      take.position(f, m) += Eigen::Vector3d(n(rng), n(rng), n(rng));
      if ((f * 7 + m * 3) % 23 == 0) take.set_valid(f, m, false);
    }
  SolveOptions o;
  o.chunk_frames = 40;
  std::vector<SolveResult> results;
  for (int threads : {1, 2, 4}) {
    o.num_threads = threads;
    results.push_back(solve_take(s, take, o));
  }
  for (std::size_t k = 1; k < results.size(); ++k) {
    const auto& a = results[0].motion.values;
    const auto& b = results[k].motion.values;
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0) << "threads " << k;
    EXPECT_EQ(results[0].iterations, results[k].iterations);
    EXPECT_EQ(std::memcmp(results[0].rms.data(), results[k].rms.data(), results[0].rms.size() * sizeof(double)), 0);
  }
}

// One SolveModel shared by every chunk, thread and concurrent call gives, bit for bit, what a model of
// each call's own gives (solve_take(subject, ...)), with the hierarchical cold start, the handover and
// the started solve.
TEST(SolveModel, SharedAcrossThreadsGivesTheResultOfPerThreadModels) {
  const Subject s = make_subject(small_humanoid(), 59, true);
  MarkerTake take = synthetic_take(s, 300, 5, nullptr);
  std::mt19937 rng(2);
  std::normal_distribution<double> n(0.0, 0.002);
  for (int f = 0; f < take.num_frames(); ++f)
    for (int m = 0; m < take.num_markers(); ++m) {
      take.position(f, m) += Eigen::Vector3d(n(rng), n(rng), n(rng));
      if ((f * 5 + m * 3) % 19 == 0) take.set_valid(f, m, false);
    }
  SolveOptions o;
  o.chunk_frames = 30;
  o.num_threads = 1;
  const SolveResult own = solve_take(s, take, o);
  const SolveResult own_started = solve_take(s, take, o, &own.motion);
  auto same = [](const SolveResult& a, const SolveResult& b) {
    return a.motion.values.size() == b.motion.values.size() &&
           std::memcmp(a.motion.values.data(), b.motion.values.data(), a.motion.values.size() * sizeof(double)) == 0 &&
           a.rms.size() == b.rms.size() &&
           std::memcmp(a.rms.data(), b.rms.data(), a.rms.size() * sizeof(double)) == 0 &&
           a.iterations == b.iterations && a.flags == b.flags && a.summary.handovers == b.summary.handovers;
  };
  const SolveModel model(s, o);
  EXPECT_EQ(&model.subject(), &s);
  EXPECT_EQ(model.num_channels(), s.skeleton.num_channels());
  EXPECT_EQ(model.num_markers(), s.layout.num_markers());
  // Within one call: the model's chunks on 1, 2 and 4 threads.
  for (int threads : {1, 2, 4}) {
    SolveOptions t = o;
    t.num_threads = threads;
    EXPECT_TRUE(same(solve_take(model, take, t), own)) << threads << " threads";
    EXPECT_TRUE(same(solve_take(model, take, t, &own.motion), own_started)) << threads << " threads";
  }
  // Concurrent calls: four threads on the one model (its cold-start stages built by whichever comes
  // first), against four threads each with a model of its own.
  const SolveModel fresh(s, o);
  std::vector<SolveResult> shared(4), separate(4);
  {
    std::vector<std::thread> pool;
    for (int i = 0; i < 4; ++i) {
      pool.emplace_back([&, i] {
        SolveOptions t = o;
        t.num_threads = 1 + i % 2;
        shared[static_cast<std::size_t>(i)] = solve_take(fresh, take, t);
        separate[static_cast<std::size_t>(i)] = solve_take(s, take, t);
      });
    }
    for (auto& th : pool) th.join();
  }
  for (int i = 0; i < 4; ++i) {
    EXPECT_TRUE(same(shared[static_cast<std::size_t>(i)], own)) << i;
    EXPECT_TRUE(same(separate[static_cast<std::size_t>(i)], own)) << i;
  }
  // Frame by frame: workspaces of one model on several threads, against a workspace with its own model.
  const int nm = s.layout.num_markers(), nc = s.skeleton.num_channels();
  auto solve_frames = [&](SolveWorkspace& ws) {
    std::vector<double> out;
    std::vector<double> q(own.motion.frame(0), own.motion.frame(0) + nc);
    std::vector<std::uint8_t> valid(static_cast<std::size_t>(nm));
    for (int f = 1; f < take.num_frames(); ++f) {
      for (int m = 0; m < nm; ++m) valid[static_cast<std::size_t>(m)] = take.valid(f, m) ? 1 : 0;
      solve_frame(s, std::span<const Eigen::Vector3d>(&take.position(f, 0), static_cast<std::size_t>(nm)), valid, q,
                  q, o, ws);
      out.insert(out.end(), q.begin(), q.end());
    }
    return out;
  };
  SolveWorkspace alone(s, o);
  const std::vector<double> expected = solve_frames(alone);
  std::vector<std::vector<double>> got(3);
  {
    std::vector<std::thread> pool;
    for (int i = 0; i < 3; ++i) {
      pool.emplace_back([&, i] {
        SolveWorkspace ws(model);
        got[static_cast<std::size_t>(i)] = solve_frames(ws);
      });
    }
    for (auto& th : pool) th.join();
  }
  for (const auto& g : got) {
    ASSERT_EQ(g.size(), expected.size());
    EXPECT_EQ(std::memcmp(g.data(), expected.data(), g.size() * sizeof(double)), 0);
  }
}

// Solving in the start motion's own storage gives the result of solving from a copy of it, bridged
// frames included, on any thread count.
TEST(SolveTake, InPlaceStartGivesTheResultOfAConstStart) {
  const Subject s = make_subject(small_humanoid(), 59, true);
  MarkerTake take = synthetic_take(s, 240, 5, nullptr);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 0.003);
  for (int f = 0; f < take.num_frames(); ++f)
    for (int m = 0; m < take.num_markers(); ++m) {
      take.position(f, m) += Eigen::Vector3d(n(rng), n(rng), n(rng));
      if ((f >= 100 && f < 110) || (f * 7 + m) % 23 == 0) take.set_valid(f, m, false);
    }
  SolveOptions o;
  o.chunk_frames = 40;
  o.num_threads = 1;
  Motion start = solve_take(s, take, o).motion;
  for (double& v : start.values) v += n(rng);  // not the solution: every frame has work to do
  for (int threads : {1, 2}) {
    o.num_threads = threads;
    const SolveResult from_const = solve_take(s, take, o, &start);
    Motion moved = start;
    const SolveResult in_place = solve_take(s, take, o, std::move(moved));
    ASSERT_EQ(in_place.motion.values.size(), from_const.motion.values.size());
    EXPECT_EQ(std::memcmp(in_place.motion.values.data(), from_const.motion.values.data(),
                          from_const.motion.values.size() * sizeof(double)), 0) << threads << " threads";
    EXPECT_EQ(in_place.motion.frame_time, from_const.motion.frame_time);
    EXPECT_EQ(in_place.flags, from_const.flags);
    EXPECT_EQ(in_place.iterations, from_const.iterations);
    int bridged = 0;
    for (auto f : in_place.flags) bridged += (f & kFrameBridged) != 0;
    EXPECT_GE(bridged, 10);
  }
  Motion wrong(10, start.num_channels, start.frame_time);
  EXPECT_THROW(solve_take(s, take, o, std::move(wrong)), Error);
}

TEST(SolveModel, OptionsMustMatchItsFrozenChannels) {
  const Subject s = make_subject(small_humanoid(), 61, false);
  const MarkerTake take = synthetic_take(s, 10, 1, nullptr);
  SolveOptions frozen;
  frozen.frozen_channels = {6};
  const SolveModel model(s, frozen);
  EXPECT_EQ(model.frozen_channels(), (std::vector<int>{6}));
  EXPECT_EQ(model.num_variables(), s.skeleton.num_channels() - 1);
  EXPECT_THROW(solve_take(model, take, SolveOptions{}), Error);
  EXPECT_NO_THROW(solve_take(model, take, frozen));
  // A workspace of the model keeps it alive and knows its subject.
  SolveWorkspace ws(model);
  EXPECT_EQ(&ws.subject(), &s);
  EXPECT_EQ(ws.model().frozen_channels(), model.frozen_channels());
  SolveOptions bad;
  bad.frozen_channels = {s.skeleton.num_channels()};
  EXPECT_THROW(SolveModel(s, bad), Error);
}

// Real take 135_02 with the shipped template: the plain cold start of the chunks at 4096 and 4352 lands in a
// wrong local minimum (frames up to 131 mm RMS, joints up to 180 degrees off, carried through the chunks by
// the warm start); the robust cold start (hierarchical + turned root candidates) finds the right one.
TEST(SolveTake, RobustColdStartAvoidsTheWrongMinimumOfTake135_02) {
  KINREPAIR_REQUIRE_DATA();
  const Subject s = load_template("cmu41");
  const MarkerTake take = c3d::to_marker_take(c3d::read(testing::data_file("takes/cmu-135_02/135_02.c3d")));
  auto worst = [](const SolveResult& r, int begin, int end) {
    double w = 0.0;
    for (int f = begin; f < end; ++f) w = std::max(w, r.rms[static_cast<std::size_t>(f)]);
    return w;
  };
  SolveOptions plain;
  plain.cold_start_candidates = 1;
  plain.cold_start_hierarchical = false;
  plain.chunk_handover = false;  // the handover would repair these chunks from their neighbours
  const SolveResult a = solve_take(s, take, plain);
  EXPECT_GT(worst(a, 4352, 4608), 0.1);  // the failure this guards against
  const SolveResult b = solve_take(s, take, SolveOptions{});
  EXPECT_LT(worst(b, 4096, 4608), 0.04);
  EXPECT_LT(b.summary.marker_rms, 0.027);  // plain: 32 mm (Vicon's own solve: 28.3 mm)
  EXPECT_LT(b.summary.marker_rms, a.summary.marker_rms);
  EXPECT_LT(b.summary.unconverged_frames, a.summary.unconverged_frames);
  // Still bit-identical for any thread count.
  SolveOptions one;
  one.num_threads = 1;
  const SolveResult c = solve_take(s, take, one);
  ASSERT_EQ(b.motion.values.size(), c.motion.values.size());
  EXPECT_EQ(std::memcmp(b.motion.values.data(), c.motion.values.data(), b.motion.values.size() * sizeof(double)), 0);
}

// Real take 135_02 with the shipped template: even the robust cold start of the chunks at 1536 and 1792 lands
// in a wrong minimum (frames 50-115 mm RMS, joints 35 cm off) while chunk 5 ends right at 12 mm; the chunk
// handover re-solves them warm from their neighbour.
TEST(SolveTakeSlow, ChunkHandoverRepairsTheWrongChunksOfTake135_02) {
  KINREPAIR_REQUIRE_DATA();
  const Subject s = load_template("cmu41");
  const MarkerTake take = c3d::to_marker_take(c3d::read(testing::data_file("takes/cmu-135_02/135_02.c3d")));
  auto worst = [](const SolveResult& r, int begin, int end) {
    double w = 0.0;
    for (int f = begin; f < end; ++f) w = std::max(w, r.rms[static_cast<std::size_t>(f)]);
    return w;
  };
  SolveOptions off;
  off.chunk_handover = false;
  const SolveResult a = solve_take(s, take, off);
  EXPECT_GT(worst(a, 1536, 2048), 0.05);  // the failure this guards against
  EXPECT_EQ(a.summary.handovers, 0);
  SolveOptions on;
  on.num_threads = 2;
  const SolveResult b = solve_take(s, take, on);
  EXPECT_LT(worst(b, 1536, 2048), 0.03);
  EXPECT_GE(b.summary.handovers, 2);
  EXPECT_LT(b.summary.marker_rms, 0.020);  // without: 24.2 mm (Vicon's own solve: 28.3 mm)
  EXPECT_LT(b.summary.max_frame_rms, a.summary.max_frame_rms);
  // Still bit-identical for any thread count.
  on.num_threads = 1;
  const SolveResult c = solve_take(s, take, on);
  ASSERT_EQ(b.motion.values.size(), c.motion.values.size());
  EXPECT_EQ(std::memcmp(b.motion.values.data(), c.motion.values.data(), b.motion.values.size() * sizeof(double)), 0);
  EXPECT_EQ(b.iterations, c.iterations);
}

TEST(SolveTake, ColdStartOptionsAreValidated) {
  SolveOptions o;
  o.cold_start_candidates = 0;
  EXPECT_THROW(o.validate(), Error);
  SolveOptions h;
  h.handover_ratio = 0.0;
  EXPECT_THROW(h.validate(), Error);
  h.handover_ratio = 1.5;
  EXPECT_THROW(h.validate(), Error);
}

TEST(SolveTake, UnmatchedLabelsAreAnError) {
  const Subject s = make_subject(small_humanoid(), 61, false);
  MarkerTake take = synthetic_take(s, 5, 1, nullptr);
  take.labels[0] = "XXXX";
  EXPECT_THROW(solve_take(s, take), Error);
  SolveOptions o;
  o.allow_missing_markers = true;
  const SolveResult r = solve_take(s, take, o);
  EXPECT_EQ(r.match.missing, (std::vector<int>{0}));
  EXPECT_EQ(r.match.extra, (std::vector<int>{0}));
}

}  // namespace
}  // namespace kinrepair
