// The repair: detect incorrect marker paths against a robust kinematic reference and fill them from
// the markers rebuilt from that reference (Perepichka et al. 2019; algorithms.md §1-3, docs/repair.md).
//
//   X  raw markers -> Y  ordinary solve of X (or the user's own solve)
//                  -> Ŷ  robust reference of X (reference.h), X̂ = LBS(Ŷ, Z)
//   detect: per frame and joint, |p̂ - p| >= joint_position_threshold or angle(R̂ Rᵀ) >=
//           joint_rotation_threshold marks the markers attached to that joint; missing markers and
//           markers far from X̂ are marked too; runs of marked frames are the intervals
//   fill:   X̄ = X̂ - P in each interval, P the Hermite blend (cubic or quintic) of the offsets
//           X̂ - X and their velocities at the interval's borders, so X̄ meets X at both ends
//   final:  Ȳ = ordinary solve of X̄.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "kinrepair/core/marker_take.h"
#include "kinrepair/core/label_swaps.h"
#include "kinrepair/core/progress.h"
#include "kinrepair/repair/invented.h"
#include "kinrepair/repair/reference.h"
#include "kinrepair/solve/solver.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

// Why a marker-interval was repaired, in priority order (an interval with several reasons gets the
// first that applies to any of its frames).
enum class IntervalReason : std::uint8_t {
  kMissing,            // the marker was not observed (occlusion)
  kFarFromReference,   // the observed marker is far from where the reference puts it (swap, spike)
  kJointDisagreement,  // a joint it rides on differs between the ordinary and the robust solve
  kRelabelled,         // the sample was another label's (a swap) and was given back to it, not filled
};
const char* interval_reason_name(IntervalReason r);  // "missing", "far-from-reference", "joint-disagreement", "relabelled"

// What in the take itself showed an interval's samples wrong (RepairInterval::evidence is a set of
// these bits). An observed sample is replaced only on evidence of its own (docs/repair.md).
enum EvidenceKind : std::uint32_t {
  kEvidenceMissing = 1u << 0,        // no sample (a gap): always filled
  kEvidenceJump = 1u << 1,           // the marker jumps against the other markers of its body part
  kEvidenceRigidDistance = 1u << 2,  // its distances to markers on the same bone break their constant length
  kEvidenceSwap = 1u << 3,           // it sits on another label's path (a label swap)
  kEvidenceFarFromModel = 1u << 4,   // farther from the model than that marker's fit residual explains
  kEvidenceOutlier = 1u << 5,        // the robust reference rejected it as an outlier
};
// The names of the bits set in `evidence`, in bit order ("missing", "jump", "rigid-distance", "swap",
// "far-from-model", "outlier").
std::vector<std::string> evidence_names(std::uint32_t evidence);

enum class BlendKind : std::uint8_t {
  kCubic,    // Algorithm 2: Hermite through position and velocity offsets
  kQuintic,  // "degree 5": also matches zero acceleration offsets at the borders
  kNone,     // no blend: X̂ as is (the "reference-only" row of the evaluation)
};
const char* blend_name(BlendKind b);  // "kinematic-cubic", "kinematic-quintic", "reference"

struct DetectOptions {
  double joint_position_threshold_m = 0.10;  // Algorithm 1's 10 cm
  double joint_rotation_threshold_deg = 30.0;  // and 30 degrees
  // A valid observed marker is marked when |X - X̂| >= max(marker_distance_threshold_m,
  // marker_distance_factor * that marker's median |X - X̂| over the take): the reference sits a
  // marker-specific distance off the true path (calibration), so the bar scales with it.
  double marker_distance_threshold_m = 0.05;
  double marker_distance_factor = 3.0;
  bool mark_outliers = true;  // samples the reference rejected as outliers are marked too
  // A far sample that sits on another marked label's rebuilt position (within that label's bar and at
  // less than half its distance to its own) is given back to that label before filling (label swaps).
  bool relabel_swaps = true;
  // Path swaps (find_path_swaps): spans where two labels traded places by their paths, given back as a
  // whole when in at least path_swap_min_far_fraction of their frames one of the two was found far
  // (the model's evidence beside the paths'). With relabel_swaps only; path_swap_min_far_fraction > 1 = off.
  PathSwapOptions path_swap;
  double path_swap_min_far_fraction = 0.5;
  // Throws kinrepair::Error naming the first setting out of its range.
  void validate() const;
};

// The evidence rule (src/repair/evidence.cc, docs/repair.md "Evidence and confidence"): a seen sample
// that detection marked is replaced only where the take itself shows it wrong near it in time.
struct EvidenceOptions {
  bool enabled = true;  // false: every marked sample is replaced (the paper's method)
  // Rigid neighbours: markers whose distance to this one has a robust spread (1.4826 x its median
  // absolute deviation over the take) of at most rigid_spread_m; a distance that departs from its
  // median by more than max(rigid_break_m, rigid_break_factor x that spread) is broken.
  double rigid_spread_m = 0.01;
  double rigid_break_m = 0.03;
  double rigid_break_factor = 8.0;
  // Jump: a sample farther than jump_accel_m_per_s2 / rate² from the midpoint of its frames either
  // side.
  double jump_accel_m_per_s2 = 300.0;
  // Far from the model, for a marker with no rigid neighbour in the take: its distance to X̂ at least
  // this many times its detection bar (DetectOptions::marker_distance_*).
  double far_factor = 2.0;
  // A marked sample stays marked when one of its run at most this many frames away has evidence.
  int dilate_frames = 2;
  // Two steps of a marker's path at most this far apart (seconds) bracket a displaced stretch: marked
  // whole, with jump evidence, when detection marked any of it (0 = off).
  double bracket_s = 1.0;
  void validate() const;
};

struct IntervalFillOptions {
  BlendKind blend = BlendKind::kCubic;
  // Padding and border search protected long fills while Δ_max was 0.5 m/s; with Δ_max 0 they measured
  // worse (docs/notes/repair-experiments.md), so both are off by default.
  int padding_frames = 0;        // each interval grows by this many frames on both sides
  int merge_gap_frames = 4;      // intervals of one marker at most this many good frames apart merge
  int search_window = 0;         // border frames are searched up to this many frames further out
  // Δ_max: clamp of each velocity offset component. It multiplies the interval length in the blend, so a
  // large one lets border noise swing long fills (0.5 m/s: 17.9 cm on long gaps without padding); on the
  // evaluation suite 0 (a blend of the position offsets alone) measured best, see docs/notes/repair-experiments.md.
  double max_velocity_offset_m_per_s = 0.0;
  // Intervals shorter than this many frames are blended towards the cubic Hermite interpolation of the
  // observed trajectory between their borders (weight 1 at 1 frame, falling linearly to 0 here); 0 = off.
  int interpolate_frames = 60;
  // Donor check: a filled interval whose marker has three or more near-rigid neighbours (spread of the
  // distance under donor_rigidity_m over donor_window_frames frames on each side) valid and unmarked
  // throughout is compared with the rigid-body fill from them. When the fill strays from it by more than
  // donor_check_m on average (the reference turned a weakly observed degree of freedom, e.g. a forearm
  // twist once a wrist marker is gone) and by more than three times the rigid fill's own error on the
  // spans beside the interval, the rigid fill is used instead (RepairInterval::fill "rigid"). 0 = off.
  // docs/notes/repair-experiments.md.
  // Only intervals up to donor_check_max_s long are checked: over longer ones a neighbour that stayed
  // rigid around the interval need not stay so through it (a 1.9 s ankle gap measured 1 -> 24 cm).
  double donor_check_m = 0.01;  // the neighbours' own rigidity bar: the fill strays more than they wobble
  double donor_rigidity_m = 0.01;
  int donor_window_frames = 60;
  double donor_check_max_s = 1.0;
  // A missing interval's fill that strays from the rigid fill by more than donor_check_max_deviation_m
  // on average is kept: neighbours that stayed rigid with the marker around the interval only (an arm
  // resting before and after, an actor standing still) say nothing about it in between, and a
  // reference that moved the marker that far from them saw the limb move (01_01: an elbow's rigid fill
  // from the torso 23 cm off). A turned forearm strays less. Neighbours all riding on the marker's own
  // joint are a real rigid body and are not capped, nor are intervals of observed samples (swaps,
  // spikes). 0 = no cap. docs/notes/repair-experiments.md.
  double donor_check_max_deviation_m = 0.075;
  // The neighbours are in view through the interval; when a distance between two of them changes there
  // by more than this, they were no rigid body through it (a knee's neighbours on thigh and shin while
  // the knee bends, a shin's with a head marker among them) and the interval is not checked. On 01_01
  // such fills were 4.4 and 3.9 cm off where the kinematic fill was 1.1 and 1.0 cm; the neighbours'
  // distances had changed by 13 cm. 0 = off. docs/notes/repair-experiments.md.
  double donor_check_max_spread_m = 0.08;
  // The rigid fill is validated on spans as long as the interval just before and after it. Where none
  // fits (a short take: HDM05's 202 frames leave no 77-frame span beside a 77-frame gap in the middle;
  // other gaps of the marker nearby), spans of half, a quarter, ... of its length are tried, down to
  // this many frames; 0 = only full-length spans. A rigid fill from neighbours on the marker's body part
  // errs about as much on a short span as on a long one. On the suite 0 -> 20 took HDM05's medium gaps
  // from 3.06 to 2.90 cm and 135_02's from 2.32 to 2.23 (docs/notes/repair-experiments.md).
  int donor_check_min_validation_frames = 20;
  // ... but only when every neighbour is within this distance of the marker (at the frame before the
  // interval): far ones (a head for a foot, the other shoulder for a finger) can keep still with it for a
  // short span and not for the interval. The demo's take lost 0.79 -> 1.02 cm to five such rigid fills
  // without this bar. 0 = no bar.
  double donor_check_short_span_max_distance_m = 0.6;
  // Limb check: an interval (missing, up to limb_check_max_s) of a marker whose whole limb was out of view
  // is one where the reference only bridged the limb between two observed poses. That bridge, the
  // pattern and rigid fills from the markers in view, the marker's own spline and the local fill
  // (FillOptions::local_*) are validated on equally long spans just before and after (the same markers
  // hidden); a fill whose error there is below limb_check_factor times the bridge's replaces the
  // kinematic fill (RepairInterval::fill "pattern", "rigid", "spline" or "local"). 0 = off.
  // docs/notes/repair-experiments.md.
  double limb_check_factor = 1.0;
  // The longest interval the limb check takes (seconds; 1 s, the donor check's, until the local fill
  // came: up to 4 s took the gaps profile's 135_02 long gaps from 1.70 to 1.55 cm).
  double limb_check_max_s = 4.0;
  // The limb check's spans may start up to this many interval lengths further out than the adjacent
  // ones when the marker has another gap there (validation_span_start); on the suite 0 -> 2 took 135_02's
  // medium gaps from 3.26 to 3.02 cm (docs/notes/repair-experiments.md).
  int limb_check_search = 2;
  // Where no span as long as the interval fits beside it, spans of half, a quarter, ... of its length
  // down to this many frames, for the fills from the marker's neighbours (rigid, local) and the bridge;
  // 0 = only full-length spans. docs/notes/repair-experiments.md.
  int limb_check_min_validation_frames = 20;
  // When the root also had fewer of its own markers in view than the trunk prior needs
  // (RobustSolveOptions::prior_trunk_min_markers) for at least half of the interval, the bridge's
  // validation error counts this many times: the reference guessed the pelvis inside the interval but saw
  // it beside it, so the bridge validates better than it was made. On the suite 1 -> 2 took 135_02's
  // medium gaps from 2.60 to 2.42 cm (docs/notes/repair-experiments.md).
  double limb_check_hidden_root_factor = 2.0;
  // Missing intervals up to this long (seconds) get the limb check whatever was in view: over a short gap
  // the marker's own spline or a donor fill, validated the same way, often beats a reference that sits a
  // few cm off the path. 0.25 s (the evaluation's short bucket) took the suite's short gaps from 1.05 /
  // 1.91 / 0.44 to 0.97 / 1.75 / 0.35 cm (135_02 / HDM05 / 01_01); longer was worse until the local fill
  // joined the candidates, and with it every missing interval up to limb_check_max_s gains
  // (docs/notes/repair-experiments.md). 0 = unobserved limbs only.
  double limb_check_any_view_max_s = 4.0;
  // The PCA fill (Gloersen & Federolf 2016) from every marker in view is the limb check's last candidate,
  // validated on the same spans with the interval's occlusion replayed (fill_validation_error's
  // replay_occlusion) and decomposed over the frames within 4 interval lengths plus 120 frames of it. It
  // replaces the kinematic fill when its error is below this factor times the best of the others' (the
  // bridge's times limb_check_factor included): PCA beats the rest clearly or not at all. 0.5 took
  // HDM05's short gaps and swaps from 1.58 / 2.57 to 1.57 / 2.39 cm and changed neither 135_02 nor
  // 01_01; 1.0 took 135_02's medium gaps from 2.21 to 2.25 (docs/notes/repair-experiments.md). 0 = off.
  double limb_check_pca_factor = 0.5;
  // ... for intervals up to this long (seconds): its decomposition over the window around a 4 s interval
  // was most of the check's time, and it won no longer interval on the suite (the gaps profile's 135_02
  // repair 4.05 -> 3.41 s, every figure the same).
  double limb_check_pca_max_s = 1.0;
  // The filled neighbours' check, after each fill pass: a missing interval that the limb check validated
  // and left to the kinematic blend gets the local fill (FillOptions::local_*) from its neighbours as the
  // pass filled them (a foot marker's frame may then hold a shank marker that was itself out of view at
  // times, which the limb check's fills from markers in view throughout cannot use), validated on the
  // bridge's spans (check_filled_neighbours). When its error there is below this factor times the
  // bridge's, it replaces the blend (RepairInterval::fill "local"). Above 1 because the bridge validates
  // better than it fills: on spans beside the interval the reference saw the marker's surroundings. On
  // the peers' gaps takes 1.0 / 1.5 / 2.0 gave 135_02 1.09 / 1.01 / 1.01 cm (1.25 without), HDM05 0.87 was
  // 0.85 at 1.5 only (docs/notes/repair-experiments.md). 0 = off.
  double filled_neighbours_factor = 1.5;
  // Only neighbours in view (unmarked) for at least this fraction of the interval's frames serve it.
  // Without this bar HDM05's trunk markers, all hidden together, were filled from each other's fills:
  // 0.87 -> 0.95 cm.
  double filled_neighbours_min_seen = 0.5;
  // The limb check's speed bar: a kinematic fill whose marker moves faster than this many times the
  // fastest any marker of its bone moved where seen in the take is replaced by the best-validating
  // candidate that stays under the bar, whatever the bridge validated (an arm whose swivel only the
  // prior holds, turned over within a few frames: 2-4 times its bone's fastest on 135_02). On the
  // peers' gaps takes 135_02 went 0.98 -> 0.88 cm at 1.5 and 1.75; 1.25 also took a trunk marker that
  // truly moved 1.3 times its seen fastest (1.04), 2.0 missed a forearm at 1.9 times (1.01); 01_01 and
  // HDM05 did not move (docs/notes/repair-experiments.md). 0 = off.
  double speed_check_factor = 1.5;
  // ... only where the bone's markers were seen moving over at least this many times the interval's
  // frames (pairs of consecutive frames, summed over its markers): an arm seen for a moment has not shown
  // how fast it goes (Plug-in Gait's arm hidden for 200 of 315 frames: 2.52 -> 2.89 cm without this).
  double speed_check_min_seen_lengths = 4.0;
  // ... and in the last pass (nothing fills the interval again) only a candidate whose validation error
  // is at most this many times the bridge's replaces it: on 135_02 the candidates beside a turned-over
  // arm validated at 3-13 cm against the bridge's 1-3 cm, and such a fill kept for good (with
  // --gaps-only, where the re-solve did not put the arm back) took the gaps from 1.01 to 1.29 cm.
  double speed_check_max_error_factor = 2.0;
  // The border offsets D = X̂ - X are blended in the frame of the marker's main joint as the reference
  // poses it, not in lab axes: an offset that comes from the bone (the subject's marker placement, a
  // twist) turns with the limb through the interval. On the suite it took 135_02 from 1.789 to 1.721 cm
  // (long gaps 2.36 -> 1.91) and HDM05 from 2.413 to 2.397, 01_01 unchanged (docs/notes/repair-experiments.md).
  bool blend_in_joint_frame = true;
  // Pose-dependent marker offsets (our addition): before the blend, X̂ of a marker with intervals is
  // corrected by a ridge regression of its offset X - X̂, in its main joint's frame, on the local
  // rotations (matrix entries) of the joints up to pose_offset_reach steps up and down the chain from
  // that joint as the reference poses them, fitted on the frames where the marker was seen and not
  // marked (fit_pose_offset_model). Skin slides over muscle that bulges as the next joint bends, and a
  // subject's joint centres a little off leave the solve a pose-dependent compromise: the rigid
  // skinning cannot follow either, and the blend only meets them at the borders. On the suite it took
  // Δpos from 1.504 / 2.158 / 0.928 to 1.418 / 1.991 / 0.802 cm (135_02 / HDM05 / 01_01;
  // docs/notes/repair-experiments.md). A marker's model is used only when, fitted on either half of its training frames
  // in time, it predicts the other half within 1.5x the squared error of a constant offset (short takes
  // overfit: docs/auto-subject.md). pose_offset_ridge: the ridge weight per training frame on the
  // unit-scale features; 0 = off.
  double pose_offset_ridge = 1e-4;
  int pose_offset_reach = 2;
  // Own-body alignment (our addition): in each frame of an interval (and its border frames) where at
  // least body_fit_min_markers other markers riding mostly on the marker's main joint are seen and not
  // marked, X̂ of the marker (and the joint's rotation the blend uses) is moved by the rigid transform
  // that best maps their X̂ onto where they were seen (Umeyama's least squares, no scaling), when that
  // transform leaves none of them more than body_fit_max_residual_m off. The reference is one pose for
  // the whole body: where other markers pull it (a chest out of view, a swapped shoulder) it can sit a
  // cm or two off a head whose other three markers are in plain view; the markers of that rigid body
  // still place it. On the suite it took HDM05's single long occlusion (a head marker, 150 frames) from
  // 0.595 to 0.134 cm and Δpos from 1.860 / 1.331 / 0.731 to 1.837 / 1.329 / 0.728 (HDM05 / 135_02 /
  // 01_01); two markers leave the roll about their axis open and measured far worse (docs/notes/repair-experiments.md).
  // 0 = off.
  int body_fit_min_markers = 3;
  double body_fit_max_residual_m = 0.005;
  // Distance constraint (our addition, after Tits, Tilmanne & Dutoit 2018's "space constraint"): after the
  // fill passes, each kinematic fill's samples are moved by the least squares that weighs their distance
  // from the fill against the distances the marker keeps to its steadiest neighbours in view: the take
  // columns whose distance to it has a robust spread (1.4826 MAD where both were seen) of at most
  // distance_constraint_max_spread_m, at most distance_constraint_neighbours of them. Each distance's
  // target is its value at the interval's two borders blended across it (the median where a border
  // lacks it); its weight 1 / ((distance_constraint_spread_factor x spread)^2 + floor^2); the fill's
  // 1 / sigma^2, sigma = distance_constraint_fill_sigma_m + distance_constraint_fill_sigma_per_s x (the
  // time to the nearer border): a fill is surest near its borders. Frames where the own-body alignment
  // had its markers (body_fit_min_markers companions in view) are left as they are: a rigid body placed
  // the marker there. Where the neighbours leave a degree of freedom open (one or two of them), the fill
  // keeps it. Rigid, pattern, spline and PCA fills of the checks are left as they are. On the gaps profile
  // it took 135_02 / HDM05 / 01_01 from 1.615 / 1.133 / 0.712 to 1.423 / 0.961 / 0.699 cm
  // (docs/notes/repair-experiments.md). distance_constraint_max_spread_m 0 = off.
  double distance_constraint_max_spread_m = 0.008;
  double distance_constraint_spread_factor = 2.0;
  double distance_constraint_floor_m = 0.003;
  double distance_constraint_fill_sigma_m = 0.003;
  double distance_constraint_fill_sigma_per_s = 0.01;
  int distance_constraint_neighbours = 6;
  // Throws kinrepair::Error naming the first setting out of its range.
  void validate() const;
};

// A person's decision on one interval of a repair (the review loop, docs/repair.md "Reviewing a repair"):
// the interval is named as the report JSON names it, by its marker's label as in the take and its first
// and last frame (0-based indices, inclusive). kReject leaves it as it was in the input; kAccept keeps it
// even when its confidence is below RepairOptions::min_confidence.
struct IntervalDecision {
  enum class Kind : std::uint8_t { kAccept, kReject };
  std::string marker;
  int first = 0, last = 0;
  Kind decision = Kind::kAccept;
};
const char* decision_name(IntervalDecision::Kind k);  // "accept", "reject"

// The repair's options, nested per stage as the pipeline runs them (repair.cc): the ordinary solve,
// the reference, detection, the fill and its passes, then the controls of what may change. Threads and
// progress are the run's (RunContext), not any nested solve's. validate() checks every level.
struct RepairOptions {
  DetectOptions detect;
  EvidenceOptions evidence;
  IntervalFillOptions fill;
  // Y and the final solve Ȳ (defaults: a plain least-squares solve, markers may be missing).
  SolveOptions ordinary_solve = [] {
    SolveOptions o;
    o.allow_missing_markers = true;  // a take with gaps is what the repair is for (validate checks it)
    return o;
  }();
  RobustSolveOptions robust;    // the default reference
  // Times the reference is solved again without the samples detection found missing, far from it or
  // rejected, starting from its own poses, before detecting again (0 = the single robust solve).
  int refine_passes = 0;
  // Refill passes (our addition): the reference solved again from the filled markers X̄ (each frame
  // from the reference's own pose, with its solve settings and the step and cost tolerances loosened to
  // refill_tolerance: 1e-3 gave the suite's figures within 0.004 cm of 1e-4 in two thirds of the
  // iterations; smoothed as before), then every interval of at least refill_min_frames frames
  // filled again from that reference (shorter ones keep the previous pass's fill). Each filled marker
  // brings what the blend learned at its own borders (a twist, an offset) into the pose of its joint,
  // which the others of that joint that are missing then share. On the suite it took Δpos from
  // 1.418 / 1.991 / 0.802 to 1.331 / 1.860 / 0.731 cm (135_02 / HDM05 / 01_01; docs/notes/repair-experiments.md).
  // Needs a reference that returns its channels (the robust solve; the neural one gets no refill).
  int refill_passes = 1;
  int refill_min_frames = 30;
  double refill_tolerance = 1e-3;
  // Gaps only (the control of the vendors' gap fillers): fill the missing samples and never change an
  // observed one. Detection then marks missing samples only (no far-from-reference, joint-disagreement
  // or relabelled intervals), intervals are neither padded nor merged across observed frames, and every
  // observed sample of the take is written back as it was.
  bool gaps_only = false;
  // Gaps longer than this are left missing, for a person to judge: a missing interval with more than
  // max_gap_frames missing frames, or more than max_gap_s seconds of them (at the take's rate), is not
  // filled and not reported as repaired (RepairResult::left_gaps counts them). 0 = no limit.
  int max_gap_frames = 0;
  double max_gap_s = 0.0;
  // Which markers may be changed (labels as in the take, or without their subject prefix): with
  // only_markers non-empty just those, and never those in exclude_markers. The others still inform the
  // solves but are written back exactly as they were (RepairResult::kept_markers). An Error names a
  // label that is in neither the take nor the subject.
  std::vector<std::string> only_markers, exclude_markers;
  // The review controls (applied after the fill, before the final solve, so the BVH sees them). An
  // interval whose confidence is below min_confidence (0..1; 0 = none) is left as it was: its samples
  // are put back from the input bit for bit (position and validity; a missing one stays missing), and it
  // is listed in RepairResult::left_intervals instead of intervals. `decisions` are a person's: a
  // rejected interval is left the same way, an accepted one is kept whatever its confidence. A decision
  // that matches no interval of the repair (marker, first and last alike), or two that disagree on
  // one, is an Error naming it: decisions belong to one take repaired with the same settings.
  double min_confidence = 0.0;
  std::vector<IntervalDecision> decisions;
  bool final_solve = true;      // solve Ȳ (the BVH output); the evaluation does not need it
  // Threads (0: all hardware threads) and progress in frames solved over the repair's solves: total =
  // frames x (ordinary + reference + refine_passes + refill_passes + final when final_solve). A reference
  // other than the default robust solve counts as done when it returns.
  RunContext run;
  // Throws kinrepair::Error naming the first setting out of its range, at any level: detect, fill,
  // ordinary_solve and robust (SolveOptions::validate, RobustSolveOptions::validate), the passes and
  // limits here. The nested solves' num_threads and progress must be left unset (run has them), and
  // ordinary_solve.allow_missing_markers must stay true.
  void validate() const;
};

struct RepairInterval {
  int marker = 0;  // take column
  int first = 0;   // frame indices, inclusive
  int last = 0;
  IntervalReason reason = IntervalReason::kMissing;
  int frames_missing = 0;  // frames of the interval where the input had no sample
  std::string fill;        // blend_name of the fill used
  // How sure the repair is that the interval needed changing, 0..1, from its evidence (docs/repair.md,
  // "Evidence and confidence"); RepairOptions::min_confidence leaves weaker intervals as they were.
  double confidence = 1.0;
  std::uint32_t evidence = 0;  // EvidenceKind bits: what in the take showed the samples wrong
  // A relabelled interval (reason kRelabelled): the take columns whose input samples it holds, in
  // column order (the other labels of the swap). Leaving one half of a swap as it was leaves the
  // other half too (RepairOptions::decisions); the report names them so that a reviewer sees it.
  std::vector<int> partners;
};

// Why an interval of the repair was left as it was in the input (RepairResult::left_intervals).
enum class LeftReason : std::uint8_t {
  kLowConfidence,  // its confidence is below RepairOptions::min_confidence
  kRejected,       // a person rejected it (RepairOptions::decisions)
};
const char* left_reason_name(LeftReason r);  // "low-confidence", "rejected"

struct LeftInterval {
  RepairInterval interval;  // as the repair found and filled it (the fill not written)
  LeftReason why = LeftReason::kLowConfidence;
};

struct RepairTimings {
  // fill: every fill pass; refill_solve: the reference's solves for the refill passes. X̂ is skinned
  // where it is read: its cost is in detect and fill.
  double ordinary_solve = 0, reference = 0, detect = 0, fill = 0, refill_solve = 0, final_solve = 0, total = 0;
};

struct RepairResult {
  MarkerTake repaired;                  // same shape as the input; layout markers complete
  std::vector<std::uint8_t> changed;    // frame-major per take sample: 1 where the repair wrote it
  std::vector<RepairInterval> intervals;
  SolveSummary input_solve;             // ordinary solve of the input (Y)
  std::optional<SolveResult> final;     // Ȳ, when RepairOptions::final_solve
  RepairTimings seconds;
  std::string reference_name;           // KinematicReference::name() of the reference used
  std::vector<Setting> reference_settings;  // and its settings() (the report's "settings"."robust")
  int untouched_markers = 0;            // take markers outside the subject's layout or unused duplicates (left as they are)
  int refill_passes = 0;                // refill passes run (none without the reference's channels)
  std::vector<std::string> missing_layout_markers;  // layout labels the take lacks
  std::vector<RepairInterval> left_gaps;  // gaps longer than RepairOptions::max_gap_*, left missing
  int kept_markers = 0;  // take markers left as they were by only_markers / exclude_markers
  // Intervals left as they were in the input by min_confidence or a person's rejection (in take column,
  // then frame order), and the intervals below min_confidence kept because a person accepted them.
  std::vector<LeftInterval> left_intervals;
  int accepted_below_confidence = 0;
};

// The whole method (file comment). `user_solve`: the caller's own ordinary solve Y (a motion of the
// subject's skeleton, one frame per take frame) instead of solving X. `reference`: null = the robust
// solve with options.robust. Throws kinrepair::Error for labels that match none of the layout, a
// user solve of the wrong size, invalid options.
RepairResult repair_take(const Subject& subject, const MarkerTake& take, const RepairOptions& options = {},
                         const KinematicReference* reference = nullptr, const Motion* user_solve = nullptr);

// repair_take on a take the caller lends: the fill uses `take`'s own storage as its copy of the
// markers without their marked samples, instead of a copy of the take (one take less in memory, 25
// bytes a sample: what a long take needs; the CLI repairs this way). `take` is given back as it was,
// bit for bit, when the call returns or throws; nothing else may read or write it during the call.
RepairResult repair_take_lent(const Subject& subject, MarkerTake& take, const RepairOptions& options = {},
                              const KinematicReference* reference = nullptr, const Motion* user_solve = nullptr);

// The figures a person reads after a repair, for the CLI's summary line, the report JSON and the
// Python module alike (counted from the result and the input take it repaired).
struct RepairSummary {
  int frames = 0;
  std::size_t intervals = 0;
  // Intervals per IntervalReason, indexed by its value.
  std::array<std::size_t, 4> intervals_by_reason{};
  std::size_t filled_samples = 0;          // samples inside the intervals
  std::size_t filled_missing_samples = 0;  // of them, where the input had none
  std::size_t missing_samples_left = 0;    // samples of the output still missing (every column)
  std::size_t left_gap_samples = 0;        // missing samples of RepairResult::left_gaps
  std::size_t left_low_confidence = 0;     // RepairResult::left_intervals by why
  std::size_t left_rejected = 0;
  InventedSummary invented;                // filled samples with no observation near them (invented.h)
  double input_solve_rms_m = 0.0;          // the ordinary solve's marker RMS
  std::optional<double> output_solve_rms_m;  // the final solve's, when run
  double frames_per_second = 0.0;          // frames / the repair's total time
  std::size_t by_reason(IntervalReason r) const { return intervals_by_reason[static_cast<std::size_t>(r)]; }
};
RepairSummary summarize_repair(const RepairResult& result, const MarkerTake& input);

}  // namespace kinrepair
