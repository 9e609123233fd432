// Joint accuracy of kinematic references (ordinary solve, robust solve, neural) on held-out motions
// with known ground truth: the exact subject of a motion clip (its own ASF skeleton with a template's
// marker layout), the clean take skinned from the motion, and the scoring of a JointTrajectory against
// the motion's own forward kinematics. Used by bench/reference_accuracy.cc (the figures of
// docs/accuracy.md, "Kinematic references on held-out takes") and tests/neural/heldout_reference_test.cc.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "kinrepair/core/marker_take.h"
#include "kinrepair/neural/training_data.h"
#include "kinrepair/repair/reference.h"
#include "kinrepair/skeleton/skeleton.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

// A subject on `skeleton` (e.g. a motion clip's own ASF skeleton) carrying `template_subject`'s marker
// layout, mapped by joint name, as the neural training data places it (neural/training_data.h,
// NeuralPlacement): each attachment keeps its weight, and its offset in metres
// (template offset * template lab scale) is converted into the skeleton's units
// (/ skeleton.metres_per_unit()). The lab: scale = skeleton.metres_per_unit(), rotation = y_up_to_z_up()
// (a Y-up ASF skeleton in a Z-up lab, as the solver's cold start expects), translation 0.
// Throws kinrepair::Error when the skeleton lacks an attachment joint (named) or has no unit
// (metres_per_unit() == 0), or the result does not validate.
Subject subject_on_skeleton(const Subject& template_subject, const Skeleton& skeleton, std::string name = {});

// `count` files spread evenly over `files` (kept in their order): index floor((2i + 1) n / (2 count)),
// i = 0 .. count-1, the middle of each of count equal parts; all of them when count >= n.
std::vector<NeuralMotionFile> spread_files(const std::vector<NeuralMotionFile>& files, int count);

// The HDM05 clips of a split list (files whose ASF is motions/hdm05/asf/HDM_*.asf), in order: in the
// validation split these are the actors mm and tr, never trained on.
std::vector<NeuralMotionFile> hdm05_files(const std::vector<NeuralMotionFile>& files);

// The HDM05 AMC files break their own ASF limits often (about 8 % of the values of a clip, e.g. femur, wrist
// and humerus angles, many by more than 0.1 rad), and the solver keeps every channel inside its limits.
// Two ways to make the truth reachable:
//   kWiden  (default) the truth stays the AMC motion as recorded (what the network was trained on); the
//           subject's limits are widened to hold it: per channel [min(lo, min v), max(hi, max v)] over the
//           clip (rotation values first wrapped by 2 pi into the limits where that is enough: the same rotation);
//   kClamp  the subject keeps the ASF limits and the truth is the motion clamped into them (another pose;
//           bench/solve_bench.cc clamps its 135_02 truth so).
enum class TruthLimits : std::uint8_t { kWiden, kClamp };

// The changes made to make truth and limits agree (TruthLimits), counted over channel values.
struct LimitChanges {
  long long values = 0;   // channel values of the motion
  long long wrapped = 0;  // rotation values moved by 2 pi into the limits (the same rotation)
  long long outside = 0;  // values still outside the limits then by more than 1e-9 (the degree-to-radian
                          // rounding of a value on its bound is not counted): clamped or widened for
};

// One held-out clip with its ground truth.
struct HeldOutClip {
  std::string name;       // the AMC file's stem, e.g. "HDM_mm_01-01_01_120"
  Subject subject;        // subject_on_skeleton(template, the clip's ASF skeleton, limits per TruthLimits)
  Motion motion;          // the AMC motion, cut to its first max_frames frames, within the limits
  LimitChanges limit_changes;
  JointTrajectory truth;  // forward kinematics of `motion` (skeleton space, skeleton units)
  MarkerTake clean;       // the subject's markers skinned from `motion` (lab metres), plus the noise; 120 Hz
  std::uint64_t seed = 0; // FNV-1a 64-bit hash of name: the same noise and corruption in any subset
};

// Reads the clip (ASF + AMC), keeps at most max_frames frames from its start (max_frames <= 0: all),
// makes truth and limits agree (`limits`, above), builds the subject, the truth and the clean take;
// noise_m > 0 adds Gaussian noise of noise_m metres per coordinate to every valid sample (portable
// draws seeded with seed ^ 1).
HeldOutClip load_held_out_clip(const NeuralMotionFile& file, const Subject& template_subject, int max_frames,
                               double noise_m, TruthLimits limits = TruthLimits::kWiden);

// Joints scored: every joint with at least one rotation channel (on the CMU/HDM05 ASF skeletons all
// but lhipjoint and rhipjoint, whose origin is the root's and whose rotation is the root's: 29 of 31).
std::vector<int> rotation_joints(const Skeleton& skeleton);

// Body parts by joint name: legs (names with hipjoint, femur, tibia, foot, toes), arms incl. hands
// (clavicle, humerus, radius, wrist, hand, fingers, thumb), torso and head (everything else: root,
// lowerback, upperback, thorax, lowerneck, upperneck, head).
enum class BodyPart : std::uint8_t { kTorso, kLegs, kArms };
inline constexpr int kNumBodyParts = 3;
BodyPart joint_body_part(std::string_view joint_name);
std::string_view body_part_name(BodyPart part);  // "torso", "legs", "arms"

// Pooled joint errors: sums and counts, so that several clips pool as sum / count.
struct JointErrorSums {
  double position_m = 0.0;    // sum of |p_est - p_true| in metres
  double rotation_rad = 0.0;  // sum of geodesic angles of R_true^T R_est
  std::int64_t count = 0;     // (frame, joint) pairs
  double mean_position_m() const { return count > 0 ? position_m / static_cast<double>(count) : 0.0; }
  double mean_rotation_rad() const { return count > 0 ? rotation_rad / static_cast<double>(count) : 0.0; }
  void add(const JointErrorSums& o) {
    position_m += o.position_m;
    rotation_rad += o.rotation_rad;
    count += o.count;
  }
};
struct JointErrors {
  JointErrorSums all;
  std::array<JointErrorSums, kNumBodyParts> parts{};  // by BodyPart
  std::int64_t frames = 0;
  void add(const JointErrors& o);
};

// Geodesic angle between two rotations, radians in [0, pi]: the angle of a^T b, computed as
// atan2(|vee(M - M^T)| / 2, (tr M - 1) / 2) (accurate near 0, unlike acos).
double rotation_angle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

// Scores `estimate` against `truth` (both skeleton space of `subject`, same frames and joints; Error
// otherwise) over every frame and each joint of `joints`: the joint origin's distance converted to
// metres by subject.lab.scale (the lab transform is rigid up to that scale, so this is the lab
// error), and the geodesic angle of the global rotations (the lab rotation cancels in R_true^T R_est).
JointErrors score_joints(const Subject& subject, const JointTrajectory& truth, const JointTrajectory& estimate,
                         const std::vector<int>& joints);

}  // namespace kinrepair
