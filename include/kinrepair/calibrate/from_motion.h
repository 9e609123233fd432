// Calibration of a subject from a marker take and an existing skeleton solve of the same take.
//
// Given the labelled markers y (lab, metres) of a take and a motion of a skeleton that already
// follows them (typically the commercial solve: Vicon's AMC next to its C3D), it estimates
//   - the lab transform lab = s * R * p + t (subject.h): s metres per skeleton unit, R, t metres;
//   - per marker its attachment (marker_layout.h): the joint it rides on, found by searching every
//     joint, its local offset, and where a marker sits between two joints (near a joint centre,
//     on the torso between lowerback / upperback / thorax) a two-joint blend with weights.
//
// Method (see docs/calibration.md):
//   1. Initial (s, R, t): s = skeleton.metres_per_unit() (when 0: the ratio of the markers' spread
//      about their centroid to the joints' spread, per frame); R is the best of the 24 axis-aligned
//      rotations (which include y_up_to_z_up()) and the rotation of a similarity fit of the mean
//      joint trajectory to the marker-centroid trajectory, each scored by the residual of the best
//      single-joint fit of every marker; t from the centroids.
//   2. Attachments with (s, R, t) fixed: for every marker and joint the offset is the linear least
//      squares solution over all frames where the marker is valid (closed form, R_j orthonormal);
//      the best joint wins, except that near-ties (RMS within tie_ratio * best + tie_margin_m, as a
//      loose solve leaves them, e.g. a shoulder marker fitting either clavicle) go to the joint whose
//      bone segments (origin to each child, or to the end site) pass closest to the marker's offset. For the pairs among the best `blend_candidates` joints the blend
//        x = w1 (G1 z1) + w2 (G2 z2),  w2 = 1 - w1
//      is linear in (w1 z1, w2 z2, w1): x - T2 = R1 (w1 z1) + R2 (w2 z2) + w1 (T1 - T2). A blend is
//      kept only when it lowers the marker's RMS clearly: by at least blend_min_gain (relative) AND
//      blend_min_gain_m (absolute), with both weights >= min_blend_weight.
//   3. Rounds, attachments fixed: with R fixed the whole problem is linear in (offsets, s, t) and is
//      solved exactly (per-marker blocks eliminated by a Schur complement); with the offsets fixed a
//      weighted Umeyama similarity fit of the skinned points to the observed markers gives (s, R, t).
//      Markers are weighted 1 / (1 + (rms / 3 cm)^2) so that a bad marker cannot drag the transform.
//      Attachments are re-chosen after the first rounds until they no longer change.
#pragma once

#include <cstdint>
#include <optional>

#include <Eigen/Core>
#include <string>
#include <vector>

#include "kinrepair/core/error.h"
#include "kinrepair/core/marker_take.h"
#include "kinrepair/skeleton/skeleton.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

struct CalibrateOptions {
  // Take frame of motion frame k is k + frame_offset; the overlap is used. Unset: the take and the
  // motion must have the same number of frames (offset 0), otherwise an Error.
  std::optional<int> frame_offset;
  // Markers valid in fewer than min_samples frames of the overlap are "never valid": an Error
  // naming them, or (skip_never_valid) left out of the subject with a warning.
  bool skip_never_valid = false;
  int min_samples = 10;
  // Labels (with or without subject prefix) left out. Unlabelled points (labels starting with '*',
  // e.g. Vicon's "*0") are always left out, with a warning.
  std::vector<std::string> exclude;

  // Joint choice: among the joints whose single-joint RMS is within tie_ratio * best + tie_margin_m,
  // the one whose bone segments pass closest to the marker wins (see the file comment).
  double tie_ratio = 1.1;
  double tie_margin_m = 0.002;

  // Two-joint blends (see the file comment).
  bool allow_blends = true;
  int blend_candidates = 5;
  double blend_min_gain = 0.2;       // relative RMS decrease
  double blend_min_gain_m = 0.001;   // absolute RMS decrease, metres
  double min_blend_weight = 0.05;

  // Rounds of step 3 (per choice of attachments); stop when a round lowers the weighted cost by less
  // than this fraction (or the cost is below 1e-28 m^2: exact data).
  int max_rounds = 100;
  double tolerance = 1e-10;
  // Frames (evenly spread) used to score the initial rotations.
  int search_frames = 300;

  std::string name;  // Subject::name

  // Throws kinrepair::Error naming the first bad setting.
  void validate() const;
};

// Fit of one marker.
struct MarkerCalibration {
  std::string label;      // without subject prefix
  int take_column = -1;   // column in the take
  std::vector<MarkerAttachment> attachments;  // as in the subject's layout
  double rms = 0.0;        // metres, over `samples`
  double max_error = 0.0;  // metres
  int samples = 0;         // frames of the overlap where the marker is valid
  double single_rms = 0.0; // metres: RMS of the best single joint (equals rms unless blended)
};

struct CalibrationReport {
  std::vector<MarkerCalibration> markers;  // in layout order
  double rms = 0.0;          // metres, over all samples of all markers
  int frames = 0;            // frames of the overlap
  int frame_offset = 0;      // take frame = motion frame + frame_offset
  int rounds = 0;            // rounds of step 3
  bool converged = false;    // stopped by the tolerance
  double metres_per_unit = 0.0;  // the skeleton's own unit factor (0 when unknown), to compare with s
  std::vector<std::string> skipped;  // take labels left out (unlabelled, excluded, never valid)
  Diagnostics diagnostics;   // warnings (skipped markers)

  // The per-marker residual table and the lab transform, one marker per line, e.g.
  //   "LFHD     head              1.00           5202   4.1 mm  max 9.8 mm".
  std::string to_text(const Subject& subject) const;
};

struct Calibration {
  Subject subject;  // skeleton as given, layout and lab transform estimated
  CalibrationReport report;
};

// Calibrates (see the file comment). The skeleton must be the one `motion` animates.
// Throws kinrepair::Error for: invalid options, a motion that does not fit the skeleton, frame
// counts that differ without a frame_offset, an offset that leaves fewer than 2 overlapping frames,
// markers that are never valid (unless skipped; the message names them), fewer than 3 usable markers.
Calibration calibrate_from_motion(const MarkerTake& take, const Skeleton& skeleton, const Motion& motion,
                                  const CalibrateOptions& options = {});

// Residuals of a subject's markers skinned with a motion against a take (e.g. Vicon's solve of a
// take skinned with a subject calibrated elsewhere). Markers are matched by label (match_markers,
// missing ones allowed and left out); take frame = motion frame + frame_offset.
struct SkinnedResiduals {
  std::vector<double> marker_rms;  // per layout marker, metres (0 when no sample)
  std::vector<int> marker_samples;
  std::vector<double> frame_rms;   // per motion frame of the overlap, metres (0 when no sample)
  double rms = 0.0;                // over all samples, metres
  int frames = 0;
};
// Throws kinrepair::Error when the motion does not fit the subject's skeleton or nothing overlaps.
SkinnedResiduals skinned_residuals(const Subject& subject, const MarkerTake& take, const Motion& motion,
                                   int frame_offset = 0);

// Differences between two motions of the same skeleton, frame by frame (same frame counts):
// joint positions in the lab (skeleton units * scale) and global joint orientations (geodesic
// angle of R_a^T R_b), averaged over joints and frames. Throws kinrepair::Error on size mismatch.
struct MotionDifference {
  double mean_position = 0.0;  // metres
  double max_position = 0.0;
  double mean_angle = 0.0;     // radians
  double max_angle = 0.0;
};
MotionDifference compare_motions(const Skeleton& skeleton, const Motion& a, const Motion& b, double scale);

// The same for two solves on different skeletons, each placed in the lab by its own transform (e.g. ours
// from `calibrate --template` against Vicon's AMC on its own ASF with the lab transform of a subject
// calibrated from it): joints matched by name (a's joints missing from b are left out), frames where
// `use` is 0 left out (empty: all). Also splits the difference into a per-joint constant and the rest:
// per joint, the mean of b's position relative to a's joint in a's joint frame (lab axes scaled to metres)
// and the mean rotation (chordal mean of R_a^T R_b); `*_after_constant` are the means left when those
// constants are removed. Throws kinrepair::Error on a size mismatch or when no joint matches.
struct JointDifference {
  std::string joint;
  Eigen::Vector3d mean_offset = Eigen::Vector3d::Zero();  // metres, in a's joint frame (lab orientation)
  double mean_position = 0.0, position_after_constant = 0.0;  // metres
  double mean_angle = 0.0, constant_angle = 0.0, angle_after_constant = 0.0;  // radians
};
struct LabMotionDifference {
  MotionDifference overall;
  double position_after_constant = 0.0;  // metres, mean over joints and frames
  double angle_after_constant = 0.0;     // radians
  std::vector<JointDifference> joints;   // a's joints found in b
};
LabMotionDifference compare_motions_in_lab(const Skeleton& skeleton_a, const Motion& a, const LabTransform& lab_a,
                                           const Skeleton& skeleton_b, const Motion& b, const LabTransform& lab_b,
                                           const std::vector<std::uint8_t>& use = {});

}  // namespace kinrepair
