// Kinematic references: the robust skeleton solve Ŷ that the repair compares the ordinary solve with
// and rebuilds markers from (algorithms.md §1: Ŷ = robust(X), X̂ = LBS(Ŷ, Z)).
//
// A reference returns global joint transforms per frame; markers are rebuilt from them by the
// subject's skinning. The first implementation is a robust optimisation solve (RobustSolveReference);
// the neural solver of Holden 2018 is the second (its own issue) and plugs in through the same class.
#pragma once

#include <string>
#include <vector>

#include "kinrepair/core/frame_grid.h"
#include "kinrepair/core/marker_take.h"
#include "kinrepair/core/progress.h"
#include "kinrepair/core/setting.h"
#include "kinrepair/repair/joint_trajectory.h"
#include "kinrepair/skeleton/skeleton.h"
#include "kinrepair/skeleton/transform.h"
#include "kinrepair/solve/solver.h"
#include "kinrepair/subject/marker_layout.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

// FK of every frame of a motion, held whole (Error when the motion does not fit the skeleton).
JointTrajectory joint_trajectory(const Skeleton& skeleton, const Motion& motion);

// Markers rebuilt from a trajectory (X̂ = LBS(Ŷ, Z)) as a take with the layout's labels, every sample
// valid, lab metres.
MarkerTake rebuild_markers(const Subject& subject, const JointTrajectory& trajectory, double rate);

// Run-time outlier removal: in each frame, while some valid marker pair has a distance outside its
// range widened by margin_fraction of the range plus margin_m, the marker with the most violations
// (largest total excess on ties) is marked invalid; a `suspect` sample (same layout as `valid`, may be
// null) is dropped before any other among those with violations. `valid` (frame-major, one per layout
// marker, over `observed` in layout order) is updated in place; returns the number of samples removed.
struct OutlierOptions {
  double margin_fraction = 0.10;
  double margin_m = 0.03;
  // Jump test (remove_take_outliers, our addition): distances alone cannot tell which half of a
  // symmetric swap is wrong (LFHD and RFHD traded keep every distance the back head markers could
  // check, so the pair is kept and the back markers dropped). A marker that moves more than jump_m
  // between two frames relative to the markers on its heaviest joint (the median of the displacements
  // of at least three of them) jumped; jumps toggle it suspect and back (a swap starts and ends with
  // one), for at most jump_max_s; a gap ends it and a jump within two frames after a gap does not start
  // it. Suspects go first when violations must be resolved. 0 = off.
  double jump_m = 0.05;
  double jump_max_s = 2.0;
  // Throws kinrepair::Error naming the first setting out of its range.
  void validate() const;
};
// Both references' first step: the take's markers in layout order with Holden 2018's run-time outlier
// removal applied, the distance ranges taken from `ordinary` (the channels of the take's ordinary solve;
// solved here with default SolveOptions when null). `rejected`, when not null, gets 1 per frame and layout marker
// where an observed sample was dropped. `who` names the caller in errors (a match that does not fit the
// layout, an ordinary solve of the wrong size).
struct LayoutMarkers {
  std::vector<Eigen::Vector3d> observed;  // frame-major, one per layout marker, lab metres
  std::vector<std::uint8_t> valid;        // observed and not rejected
};
LayoutMarkers remove_take_outliers(const Subject& subject, const MarkerTake& take, const MarkerMatch& match,
                                   const Motion* ordinary, const OutlierOptions& options, int num_threads,
                                   std::vector<std::uint8_t>* rejected, const char* who);

// What a reference solve gives: Ŷ, and what the repair may use beside it.
struct ReferenceSolve {
  JointTrajectory globals;  // Ŷ: every frame of the take, every joint of the subject's skeleton
  // Its joint channels (num_frames x the skeleton's channels), when the reference has them (the robust
  // solve); empty otherwise (the neural reference: the final solve then starts cold).
  Motion channels;
  // Per frame and layout marker, 1 where the reference dropped an observed sample as an outlier; empty
  // when it reports none.
  FrameGrid<std::uint8_t> rejected;
  bool has_channels() const { return channels.num_frames > 0; }
};

// How a reference behaves, for the repair's stages that must allow for it (instead of reading one
// reference's options).
struct ReferenceTraits {
  // Frames of the temporal filter on its output (0 or 1: none): solving a frame again changes its
  // neighbours up to half this far (the margin of the repair's re-solve of swapped spans).
  int smoothing_window = 0;
  // With fewer of the root's own markers in view than this, the reference guessed the root's pose
  // rather than seeing it (the limb check weighs its bridge by that: IntervalFillOptions::
  // limb_check_hidden_root_factor). At least 1.
  int guessed_root_below = 2;
};

class KinematicReference {
 public:
  virtual ~KinematicReference() = default;
  virtual std::string name() const = 0;
  // Robust joint transforms for every frame of `take` (layout marker k in column match.take_column[k],
  // -1 when absent). `ordinary` is the ordinary solve of the same take (its channels) when the caller has
  // one (a reference may use it, e.g. for distance ranges), else null. Threads and progress (in frames) from
  // `run`. Throws kinrepair::Error when the take or subject do not fit the reference.
  virtual ReferenceSolve solve(const Subject& subject, const MarkerTake& take, const MarkerMatch& match,
                               const Motion* ordinary, const RunContext& run) const = 0;
  // Whether resolve() is available: the repair's refinement, its re-solve of swapped spans and its refill
  // passes need it, and are skipped for a reference without it.
  virtual bool can_resolve() const { return false; }
  // The reference solved again from `markers` (the take's columns, any subset of frames), each frame
  // starting from the pose `start` gives it (same number of frames, the skeleton's channels), with the
  // solve's step and cost tolerances loosened to at least `tolerance`. `start` is taken by value so that
  // a caller done with it can move it in (the robust solve solves in its storage). The default throws
  // kinrepair::Error (a reference with can_resolve() false).
  virtual ReferenceSolve resolve(const Subject& subject, const MarkerTake& markers, Motion start,
                                 double tolerance, const RunContext& run) const;
  // The reference's own settings for the repair report (name and value), in a fixed order.
  virtual std::vector<Setting> settings() const { return {}; }
  virtual ReferenceTraits traits() const { return {}; }
};

struct RobustSolveOptions {
  OutlierOptions outliers;
  // The solve of the cleaned markers: Cauchy loss (a marker 5 cm off weighs half: calibrated subjects
  // fit real takes to 1-3 cm RMS, so a smaller scale discards good markers; measured in docs/notes/repair-experiments.md)
  // and a pull toward the previous frame's pose, so what outlier removal left cannot drag it far.
  SolveOptions solve = [] {
    SolveOptions o;
    o.loss = RobustLoss::kCauchy;
    o.loss_scale = 0.05;
    o.smoothness_weight = 1e-4;
    o.allow_missing_markers = true;  // a take with gaps is what a reference is for (validate checks it)
    return o;
  }();
  // Zero-phase temporal filter of the joint transforms afterwards: Savitzky-Golay (quadratic) over this
  // many frames (odd; 1 or 0 = none), see smooth_trajectory.
  int smoothing_window = 7;
  // Joints none of whose markers (those of the joint and of every joint below it) were used in a run of
  // frames (all missing or rejected: a leg out of view) keep no pose of their own there; their local
  // rotations are interpolated between the run's borders instead (interpolate_unobserved_joints).
  bool interpolate_unobserved = true;
  // Partly observed limbs: a limb joint (one with at most prior_max_markers layout markers on it and
  // below it) that lost some of those markers in a run of frames is underdetermined there (e.g. the
  // forearm's twist with one wrist marker gone), and the solve alone puts it wherever its iterations
  // stop. With prior_weight > 0 the take is solved a second time, every frame from a prior pose whose
  // rotation channels of such joints are interpolated between the run's fully observed borders and with
  // a pull of prior_weight toward it (SolveOptions::smoothness_weight), so that what the markers in view
  // leave open follows the interpolation (partly_observed_prior). Measured in docs/notes/repair-experiments.md.
  double prior_weight = 1e-3;
  int prior_max_markers = 8;
  // The same prior for trunk joints (the root and the others with more markers below them): in frames
  // where fewer than this many of the joint's own markers (attachment of largest weight) are used, its
  // rotation channels (the root's translation too) are interpolated in the prior pose. With the pelvis
  // markers gone the root and the spine above it trade places freely under the upper body's markers,
  // and the legs hanging from a turned root swing far. 0: off. Measured in docs/notes/repair-experiments.md.
  int prior_trunk_min_markers = 2;
  // Hidden markers: in the frames solved again from the prior, every joint (the root, the spine, a limb
  // joint) with fewer than hidden_fill_min_own_markers of its own markers in view gets each of its own
  // markers that is missing there, in a gap of at most hidden_fill_max_s, put back at the fill of it that
  // validates best, when that fill, tried on spans as long as the gap beside it where the marker was seen
  // (fill_validation_error), missed the seen path by at most hidden_fill_max_error_m on average. The
  // candidates: the marker's own cubic spline through the gap (fill_span kSpline), and with
  // hidden_fill_pca the PCA fill from the markers in view (kPca, validated with the gap's occlusion
  // replayed, from the frames within hidden_fill_pca_window_lengths gap lengths plus
  // hidden_fill_pca_window_frames of it). A body part out of view for under a second moves smoothly, and
  // the markers in view predict it; the interpolated prior alone let them turn a hidden pelvis or spine,
  // and left a partly seen limb's joints to guesswork (docs/notes/repair-experiments.md). Gaps up to 4 s
  // and fills validated within 3 cm (first 1 s and 2 cm): the validation, not the length, decides, and with
  // the distance constraint after the fills it took the gaps profile's 135_02 from 1.423 to 1.359 cm and
  // HDM05's other seeds from 1.323 to 0.983. hidden_fill_max_s or hidden_fill_min_own_markers 0 = off.
  double hidden_fill_max_s = 4.0;
  int hidden_fill_min_own_markers = 3;
  double hidden_fill_max_error_m = 0.03;
  bool hidden_fill_pca = true;
  // PCA is tried for gaps up to this long (seconds), the spline for gaps up to hidden_fill_max_s: PCA's
  // validation over the window of a long gap cost the gaps profile's 135_02 repair 0.5 s of 3.4 for
  // 0.006 cm (1.245 against 1.251).
  double hidden_fill_pca_max_s = 1.0;
  int hidden_fill_pca_window_lengths = 4;
  int hidden_fill_pca_window_frames = 120;
  // PCA is not tried for a gap whose spline validates within this (metres): PCA's validation was most of
  // these fills' time (0.17 -> 0.07 s on the demo take without it there) and won no such gap on the suite.
  double hidden_fill_spline_good_m = 0.003;
  // Throws kinrepair::Error naming the first setting out of its range (solve's own through
  // SolveOptions::validate; its threads and progress must be left unset: they come from the RunContext).
  void validate() const;
};

// The robust optimisation solve: outlier removal with distance ranges from the ordinary solve (solved
// here with default options when the caller passes none), then the robust solve, the second solve of
// partly observed limbs from their interpolated prior (prior_weight), the interpolation of unobserved
// limbs (interpolate_unobserved), then the filter.
class RobustSolveReference : public KinematicReference {
 public:
  explicit RobustSolveReference(RobustSolveOptions options = {}) : options_(std::move(options)) {}
  std::string name() const override { return "robust-solve"; }
  ReferenceSolve solve(const Subject& subject, const MarkerTake& take, const MarkerMatch& match,
                       const Motion* ordinary, const RunContext& run) const override;
  // solve_take of `markers` with options.solve from `start`, then the same smoothing; no outlier removal
  // or priors (the caller has taken out what it found wrong).
  bool can_resolve() const override { return true; }
  ReferenceSolve resolve(const Subject& subject, const MarkerTake& markers, Motion start, double tolerance,
                         const RunContext& run) const override;
  std::vector<Setting> settings() const override;
  // Its smoothing window, and the trunk prior's bar (prior_trunk_min_markers, at least 1).
  ReferenceTraits traits() const override;
  const RobustSolveOptions& options() const { return options_; }

 private:
  RobustSolveOptions options_;
};

// Savitzky-Golay smoothing (quadratic, `window` frames, odd) of global joint transforms in place:
// translations filtered directly; rotations as unit quaternions sign-aligned to the window's centre,
// filtered and renormalised. Working on transforms, not channels, makes it blind to how each frame's
// Euler angles were chosen (independently cold-started chunks may pick other, equivalent angles).
// Where smooth_trajectory_rewrites(window, frames), every rotation is written from its filtered
// quaternion, so the trajectory may be held compact beforehand at no cost in bits.
void smooth_trajectory(JointTrajectory& trajectory, int window);
inline bool smooth_trajectory_rewrites(int window, int num_frames) { return window > 1 && num_frames >= window; }

}  // namespace kinrepair
