// The robust reference's steps that tests check on their own (private to the library; the public API
// is RobustSolveReference in kinrepair/repair/reference.h): the distance ranges and run-time outlier
// removal of Holden 2018, the jump test, the priors of limbs and trunk out of view, and the channel
// filter.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "kinrepair/repair/reference.h"

namespace kinrepair {

// Per pair of layout markers, the range of distances (metres) the subject's skinned markers take over
// a set of poses: what a plausible observation may show (Holden 2018's run-time outlier test).
struct MarkerDistanceRanges {
  int num_markers = 0;
  std::vector<float> lo, hi;  // num_markers^2, symmetric; lo > hi for pairs never seen together

  // From the skinned markers of every frame of `trajectory` (e.g. the ordinary solve of the take:
  // where a swap pulls it, the skinned markers still keep the skeleton's own distances).
  static MarkerDistanceRanges from_trajectory(const Subject& subject, const JointTrajectory& trajectory);
  // The same from a motion's channels, FK frame by frame (the same bits as from_trajectory of
  // joint_trajectory(skeleton, motion), without holding the trajectory).
  static MarkerDistanceRanges from_motion(const Subject& subject, const Motion& motion);
};

// Run-time outlier removal (OutlierOptions, reference.h): in each frame, while some valid marker pair
// has a distance outside its range widened by margin_fraction of the range plus margin_m, the marker
// with the most violations is marked invalid; `suspect` samples go first.
int remove_outlier_markers(const MarkerDistanceRanges& ranges, const std::vector<Eigen::Vector3d>& observed,
                           std::vector<std::uint8_t>& valid, int num_frames, const OutlierOptions& options = {},
                           int num_threads = 0, const std::vector<std::uint8_t>* suspect = nullptr);

// The jump test's suspects (OutlierOptions::jump_m): frame-major, one per layout marker, over
// `observed` / `valid` in layout order; rate in Hz (0: jump_max_s counts 120 frames per second).
std::vector<std::uint8_t> jump_suspects(const Subject& subject, const std::vector<Eigen::Vector3d>& observed,
                                        const std::vector<std::uint8_t>& valid, int num_frames, double rate,
                                        const OutlierOptions& options);

// The prior pose of RobustSolveOptions::prior_weight: `motion` (the solve) with, for every joint with
// at most max_markers layout markers on it and below it and every run of frames in which some of them
// were not used (`used`: frame-major, per layout marker), that joint's rotation channels interpolated
// linearly (angles unwrapped) between the run's borders, held at a clip end; with trunk_min_markers > 0
// also every other joint (the root included, with its translation channels) in the runs of frames where
// fewer than trunk_min_markers of its own markers were used (see RobustSolveOptions). Returns the number
// of (frame, joint) values changed.
long partly_observed_prior(const Subject& subject, const std::vector<std::uint8_t>& used, int max_markers,
                           Motion& motion, int trunk_min_markers = 0);

// For each joint and each run of frames in which no marker of the joint or of any joint below it is
// valid in `used` (frame-major, one per layout marker), the joint's local transform (relative to its
// parent) is interpolated between the run's border frames (rotation by slerp, translation linearly; held
// from the one border at a clip end; left alone in a take where it is never observed), and the globals of
// those frames are rebuilt. An optimisation solve holds such a limb at its last pose relative to its
// parent (the smoothness pull), which drifts far from a limb that moves; the interpolation follows the
// limb from one observed pose to the next. Returns the number of (frame, joint) pairs changed.
long interpolate_unobserved_joints(const Subject& subject, const std::vector<std::uint8_t>& used,
                                   JointTrajectory& trajectory);

// Ŷ from a reference's joint channels: FK of every frame, the unobserved joints interpolated
// (interpolate_unobserved_joints, when `unobserved_from` gives the markers used), then smoothed
// (smooth_trajectory). Held compact when the smoother rewrites every rotation; the same transforms as
// those three steps on a whole trajectory, bit for bit.
JointTrajectory reference_trajectory(const Subject& subject, const Motion& motion,
                                     const std::vector<std::uint8_t>* unobserved_from, int smoothing_window);

// Savitzky-Golay smoothing (quadratic, `window` frames, odd) of every channel of a motion in place;
// channels flagged in `is_angle` are unwrapped (2 pi jumps removed) before and wrapped back after.
// Ends use the nearest full window's fit. window <= 1 or fewer frames than the window: unchanged.
void smooth_motion(Motion& motion, const std::vector<std::uint8_t>& is_angle, int window);

}  // namespace kinrepair
