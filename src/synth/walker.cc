#include "kinrepair/synth/walker.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "kinrepair/core/error.h"

namespace kinrepair::synth {
namespace {

using Eigen::AngleAxisd;
using Eigen::Matrix3d;
using Eigen::Vector3d;

// One rigid segment pose in the lab frame.
struct Pose {
  Matrix3d R = Matrix3d::Identity();
  Vector3d t = Vector3d::Zero();
  Vector3d apply(const Vector3d& local) const { return R * local + t; }
  Pose then(const Vector3d& joint_offset, const Matrix3d& rotation) const {
    return {R * rotation, t + R * joint_offset};
  }
};

Matrix3d about_x(double a) { return AngleAxisd(a, Vector3d::UnitX()).toRotationMatrix(); }
Matrix3d about_y(double a) { return AngleAxisd(a, Vector3d::UnitY()).toRotationMatrix(); }
Matrix3d about_z(double a) { return AngleAxisd(a, Vector3d::UnitZ()).toRotationMatrix(); }

// Marker labels, in the order of the take's columns.
const std::array<const char*, 35> kLabels = {
    "LFHD", "RFHD", "LBHD", "RBHD", "C7",   "T10",  "CLAV", "STRN", "LSHO", "LELB", "LWRA", "LWRB",
    "LFIN", "RSHO", "RELB", "RWRA", "RWRB", "RFIN", "LFWT", "RFWT", "LBWT", "RBWT", "LTHI", "LKNE",
    "LSHN", "LANK", "LHEE", "LTOE", "RTHI", "RKNE", "RSHN", "RANK", "RHEE", "RTOE", "LMT5"};

// Positions of every marker at time t (seconds), lab frame, metres; x lateral (+ = left), y forward.
void walker_markers(const WalkerOptions& o, double t, std::vector<Vector3d>& out) {
  const double phase = 2.0 * M_PI * o.stride_frequency * t;
  // Pelvis: forward walk, vertical bob at twice the stride frequency, slight yaw sway.
  Pose pelvis;
  pelvis.t = Vector3d(0.02 * std::sin(phase), o.walking_speed * t, 0.95 + 0.02 * std::cos(2 * phase));
  pelvis.R = about_z(0.06 * std::sin(phase));
  // Torso leans and counter-rotates; head nods a little.
  const Pose torso = pelvis.then(Vector3d(0, 0, 0.10), about_z(-0.10 * std::sin(phase)) * about_x(-0.05));
  const Pose head = torso.then(Vector3d(0, 0, 0.55), about_x(0.05 * std::sin(2 * phase)));
  // Legs: hip flexion ±25°, knee flexion 5..60° peaking in swing, ankle ±15°.
  auto leg = [&](double side, double ph, std::array<Pose, 3>& seg) {
    const double hip = 0.44 * std::sin(ph);
    const double knee = 0.09 + 0.5 * std::max(0.0, std::sin(ph - 0.6));
    const double ankle = 0.26 * std::sin(ph + 0.4);
    seg[0] = pelvis.then(Vector3d(side * 0.09, 0, -0.05), about_x(hip));  // thigh
    seg[1] = seg[0].then(Vector3d(0, 0, -0.42), about_x(-knee));            // shank
    seg[2] = seg[1].then(Vector3d(0, 0, -0.41), about_x(ankle));            // foot
  };
  // Arms swing against the legs; elbows flex a little.
  auto arm = [&](double side, double ph, std::array<Pose, 3>& seg) {
    seg[0] = torso.then(Vector3d(side * 0.19, 0, 0.42), about_x(-0.35 * std::sin(ph)) * about_y(side * 0.08));
    seg[1] = seg[0].then(Vector3d(0, 0, -0.29), about_x(0.3 + 0.2 * std::sin(ph)));
    seg[2] = seg[1].then(Vector3d(0, 0, -0.26), Matrix3d::Identity());
  };
  std::array<Pose, 3> left_leg, right_leg, left_arm, right_arm;
  leg(+1, phase, left_leg);
  leg(-1, phase + M_PI, right_leg);
  arm(+1, phase + M_PI, left_arm);
  arm(-1, phase, right_arm);

  auto arm_markers = [&](double s, const std::array<Pose, 3>& a, Vector3d* m) {
    m[0] = a[0].apply(Vector3d(s * 0.02, 0, 0.04));    // SHO
    m[1] = a[1].apply(Vector3d(s * 0.04, -0.02, 0));   // ELB
    m[2] = a[2].apply(Vector3d(s * 0.03, 0, 0));       // WRA
    m[3] = a[2].apply(Vector3d(-s * 0.03, 0, 0));      // WRB
    m[4] = a[2].apply(Vector3d(0, 0.01, -0.08));       // FIN
  };
  auto leg_markers = [&](double s, const std::array<Pose, 3>& l, Vector3d* m) {
    m[0] = l[0].apply(Vector3d(s * 0.07, 0.02, -0.22));  // THI
    m[1] = l[1].apply(Vector3d(s * 0.05, 0, 0));         // KNE
    m[2] = l[1].apply(Vector3d(s * 0.05, 0.03, -0.2));   // SHN
    m[3] = l[2].apply(Vector3d(s * 0.04, 0, 0));         // ANK
    m[4] = l[2].apply(Vector3d(0, -0.06, -0.05));        // HEE
    m[5] = l[2].apply(Vector3d(0, 0.14, -0.06));         // TOE
  };
  out.resize(kLabels.size());
  Vector3d* m = out.data();
  m[0] = head.apply(Vector3d(0.05, 0.08, 0.12));
  m[1] = head.apply(Vector3d(-0.05, 0.08, 0.12));
  m[2] = head.apply(Vector3d(0.06, -0.08, 0.10));
  m[3] = head.apply(Vector3d(-0.06, -0.08, 0.10));
  m[4] = torso.apply(Vector3d(0, -0.08, 0.48));
  m[5] = torso.apply(Vector3d(0, -0.11, 0.18));
  m[6] = torso.apply(Vector3d(0, 0.07, 0.42));
  m[7] = torso.apply(Vector3d(0, 0.11, 0.25));
  arm_markers(+1, left_arm, m + 8);
  arm_markers(-1, right_arm, m + 13);
  m[18] = pelvis.apply(Vector3d(0.12, 0.08, 0.05));
  m[19] = pelvis.apply(Vector3d(-0.12, 0.08, 0.05));
  m[20] = pelvis.apply(Vector3d(0.07, -0.10, 0.06));
  m[21] = pelvis.apply(Vector3d(-0.07, -0.10, 0.06));
  leg_markers(+1, left_leg, m + 22);
  leg_markers(-1, right_leg, m + 28);
  m[34] = left_leg[2].apply(Vector3d(0.05, 0.08, -0.06));
}

}  // namespace

void WalkerOptions::validate() const {
  if (frames < 1) throw Error(fmt::format("walker: frames must be >= 1 (got {})", frames));
  if (!(rate > 0 && std::isfinite(rate))) throw Error(fmt::format("walker: rate must be > 0 (got {})", rate));
  if (!(noise_sigma >= 0)) throw Error("walker: noise_sigma must be >= 0");
  if (!(gap_fraction >= 0 && gap_fraction < 0.9)) throw Error("walker: gap_fraction must be in [0, 0.9)");
  if (max_gap_frames < 3) throw Error("walker: max_gap_frames must be >= 3");
}

MarkerTake make_walker_take(const WalkerOptions& o) {
  o.validate();
  const int markers = static_cast<int>(kLabels.size());
  MarkerTake take(o.frames, markers);
  take.labels.assign(kLabels.begin(), kLabels.end());
  take.rate = o.rate;
  take.first_frame = 1;
  take.source_units = "mm";
  take.gap_rule = "synthetic gaps";

  // Clean motion plus noise; draws come in a fixed order so the seed fixes every sample.
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<Vector3d> frame;
  for (int f = 0; f < o.frames; ++f) {
    walker_markers(o, f / o.rate, frame);
    for (int m = 0; m < markers; ++m) {
      Vector3d p = frame[m];
      if (o.noise_sigma > 0) p += o.noise_sigma * Vector3d(noise(rng), noise(rng), noise(rng));
      take.set(f, m, p);
    }
  }

  // Occlusion gaps: per marker, gaps of random length until its share of missing samples is used.
  std::uniform_int_distribution<int> gap_length(3, std::max(3, o.max_gap_frames));
  std::uniform_int_distribution<int> gap_start(0, o.frames - 1);
  for (int m = 0; m < markers; ++m) {
    const int budget = static_cast<int>(o.gap_fraction * o.frames);
    int removed = 0;
    for (int tries = 0; removed < budget && tries < 1000; ++tries) {
      const int len = std::min(gap_length(rng), budget - removed);
      const int start = gap_start(rng);
      for (int f = start; f < std::min(o.frames, start + len); ++f) {
        if (take.valid(f, m)) ++removed;
        take.set_valid(f, m, false);
      }
    }
  }
  return take;
}

}  // namespace kinrepair::synth
