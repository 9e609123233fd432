// The per-frame kinematic solver: joint channels from labelled markers.
//
// For one frame with observed lab positions y_m (metres) and validity v_m it minimises
//   E(q) = sum over valid m of  w_m * rho(|skin(q)_m - y_m|)  +  s * sum_c k_c^2 (q_c - p_c)^2
// over the skeleton's channels q (all of them, except SolveOptions::frozen_channels), subject to each
// channel's limits lo_c <= q_c <= hi_c. skin() is the subject's linear blend skinning in the lab
// (subject.h), rho the loss (plain squares by default, Huber or Cauchy on request), the second term
// the optional temporal smoothness pull toward the prior pose p (the warm start, i.e. the previous
// frame's solution) with k_c = 1 per radian and 1 per metre for translations.
//
// Method: Levenberg-Marquardt with analytic Jacobians (d marker / d rotation channel =
// axis_world x (attachment point - joint origin), blended by the weights; d / d translation channel =
// the parent's axis), normal equations accumulated marker by marker straight into J^T J (no dense J)
// and factored by a sparse Cholesky that follows the skeleton tree (no fill-in: a channel couples only
// with its ancestors). Limits: projected steps with an active set (a channel at a bound whose gradient
// points outward is held for that step; every step is clamped into the box; LM accepts only steps that
// lower E). Robust losses use IRLS weights, which majorise Huber and Cauchy, so accepted steps also
// lower the robust cost. See docs/solve.md.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "kinrepair/core/marker_take.h"
#include "kinrepair/core/progress.h"
#include "kinrepair/skeleton/skeleton.h"
#include "kinrepair/skeleton/transform.h"
#include "kinrepair/subject/marker_layout.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

enum class RobustLoss : std::uint8_t {
  kNone,    // rho(r) = r^2 (an ordinary, "commercial" solve: spikes and swaps pull it)
  kHuber,   // r^2 up to loss_scale, then 2 k r - k^2 (IRLS weight k / r)
  kCauchy,  // k^2 log(1 + r^2 / k^2) (IRLS weight 1 / (1 + r^2 / k^2))
};

struct SolveOptions {
  // Iterations (each one linear solve) for a warm-started frame and for a cold start (first frame of a
  // chunk, from initial_pose()).
  int max_iterations = 20;
  int cold_max_iterations = 200;
  // Stop when the largest channel change of a step is below this (radians; metres for translations).
  double step_tolerance = 1e-5;
  // Stop when an accepted step lowers E by less than this fraction.
  double cost_tolerance = 1e-5;
  // Initial LM damping (relative to the diagonal of J^T J).
  double initial_lambda = 1e-5;

  // Frames with fewer valid markers are not solved but bridged (see solve_take). At least 3 are needed
  // to pin the root's six degrees of freedom; more do not guarantee that every limb is determined.
  int min_valid_markers = 3;
  // Per layout marker weight w_m (>= 0, finite); empty means all 1.
  std::vector<double> marker_weights;
  // Channel indices held at their initial values (e.g. skeleton.find_joint + first_channel).
  std::vector<int> frozen_channels;

  RobustLoss loss = RobustLoss::kNone;
  double loss_scale = 0.02;        // metres, the k of the robust losses
  double smoothness_weight = 0.0;  // s above, per rad^2 / m^2 (relative to marker errors in m^2)

  // solve_take: frames are solved in fixed chunks of chunk_frames (independent of the thread count);
  // each chunk starts with a cold solve warmup_frames before its first frame and warms up through them,
  // so the result is bit-identical for any thread count.
  int chunk_frames = 256;
  int warmup_frames = 8;
  // solve_take: robust cold start of a chunk. For each of cold_start_candidates root placements (the
  // standard initial_pose() turned by k / n of a turn about the lab vertical, Z, through the markers'
  // centroid) it runs the plain whole-body solve and, when cold_start_hierarchical, a hierarchical one:
  // stage d frees only the channels of joints at most d channelled joints from the root and fits only
  // the markers attached to those joints (d = 0: the root on the pelvis markers, ...), then the whole
  // body. The lowest final cost wins (the first on ties), so the work depends only on the frame.
  // cold_start_candidates = 1 and cold_start_hierarchical = false give the plain cold solve from
  // initial_pose(). The candidates need a root with three Euler rotations and three translations, none
  // frozen (otherwise only the plain cold solve is run). Ordinary warm-started frames are not affected.
  int cold_start_candidates = 2;
  bool cold_start_hierarchical = true;
  // solve_take: chunk handover, after all chunks are solved. For k = 1, 2, ... in order, chunk k's first
  // frame is also solved warm from chunk k-1's last frame; when that fits clearly better (RMS below
  // handover_ratio times the chunk's own, and at least 1 mm lower), the whole chunk is re-solved warm
  // from there and the re-solve is kept when its sum of squared marker errors over the chunk is lower.
  // Then the same backwards (k = n-2, ..., 0: chunk k re-solved from its last frame down, warm from chunk
  // k+1's first frame). This catches a chunk whose cold start fell into a wrong minimum that its
  // neighbours did not. Sequential and schedule-independent, so still bit-identical for any thread count.
  bool chunk_handover = true;
  double handover_ratio = 0.8;
  int num_threads = 0;  // 0: all hardware threads
  // solve_take: layout markers missing from the take are treated as never observed instead of an error.
  bool allow_missing_markers = false;
  // solve_take: progress in frames (total = the take's frames), reported as each chunk is solved (the
  // chunk handover afterwards is not counted). Does not change the result.
  ProgressCallback progress;

  // Throws kinrepair::Error naming the first bad setting (negative counts, tolerances, weights...).
  void validate() const;
};

// Per-frame flags (bits).
enum FrameFlag : std::uint8_t {
  kFrameBridged = 1,       // too few valid markers: interpolated from the neighbouring solved frames
  kFrameNotConverged = 2,  // the iteration limit was reached before the tolerances
  kFrameColdStart = 4,     // solved from initial_pose() (first solvable frame of a chunk)
};

// Outcome of one solve_frame.
struct FrameSolve {
  bool solved = false;      // false: too few valid markers, the solution is the (clamped) initial pose
  bool converged = false;   // stopped by a tolerance, not by the iteration limit
  int iterations = 0;       // linear solves (accepted or not)
  int valid_markers = 0;
  double rms = 0.0;         // RMS marker error over the valid markers, metres (0 when none)
  double cost = 0.0;        // final E
};

// The solver's constant analysis of one subject, built once and shared (the model of Pinocchio's
// Model / Data split; SolveWorkspace is the data). It holds what follows from the topology alone: the
// variables (channels not in options.frozen_channels, in channel order) and each channel's limits, the
// flattened attachments with every marker's chain (the channels on the root paths of its attachment
// joints) and the markers grouped by chain, the sparsity of J^T J with the order of the Cholesky
// elimination (leaves first along the tree: a variable couples only with its ancestors, so there is no
// fill-in; a marker blended across branches makes it dense), and for solve_take's cold start the
// root's Euler order and the stages of the hierarchical cold start (each a model of its own, built on
// first use). Of the options only frozen_channels is read: one model serves solves with any other
// options (loss, weights, tolerances, threads...) and the same frozen channels.
//
// Immutable after construction and safe to share between threads: every const member, and any number
// of SolveWorkspaces built from it, may be used concurrently (the lazy cold-start stages are built
// under a once_flag). Copies are cheap and share one analysis. It keeps a pointer to the subject, which
// must outlive it and every copy and workspace. Offsets, attachment weights, bone offsets and the lab
// transform are read at each solve, so calibration may change them between solves; the topology
// (joints, channels and their dof, markers and their attachment joints) and the channel limits, which
// are copied here, must not change while the model is in use.
class SolveModel {
 public:
  // Throws kinrepair::Error when the subject is invalid or a frozen channel is out of range.
  explicit SolveModel(const Subject& subject, const SolveOptions& options = {});

  const Subject& subject() const;
  const std::vector<int>& frozen_channels() const;  // as given in the options
  int num_channels() const;
  int num_variables() const;  // channels that are not frozen
  int num_markers() const;

  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  std::shared_ptr<const Impl> impl_;
};

// Per-thread mutable state for solving frames of one subject (the data of the model above: the FK
// buffers of the current and trial pose, the normal equations and their factor). Build one per thread
// from a shared SolveModel (cheap: allocation only) and reuse it: solve_frame allocates nothing. Not
// safe for concurrent use; no state carries from one solve_frame call to the next (the result of a call
// depends only on its arguments and the subject). It keeps its model alive; the subject must outlive it.
class SolveWorkspace {
 public:
  explicit SolveWorkspace(const SolveModel& model);
  // Builds a model of its own: SolveWorkspace(SolveModel(subject, options)). Throws as that does.
  explicit SolveWorkspace(const Subject& subject, const SolveOptions& options = {});
  ~SolveWorkspace();
  SolveWorkspace(SolveWorkspace&&) noexcept;
  SolveWorkspace& operator=(SolveWorkspace&&) noexcept;

  const Subject& subject() const;
  const SolveModel& model() const;

  // FK + skinning at `pose` (num_channels values); then globals() (skeleton units) and markers_lab()
  // (metres, one per layout marker) describe it. No allocation.
  void evaluate(std::span<const double> pose);
  const RigidTransform* globals() const;
  const Eigen::Vector3d* markers_lab() const;

  // Jacobian of every skinned marker in the lab (3 rows per layout marker, metres) with respect to
  // every channel (radians / skeleton units), frozen or not, at `pose`: out is resized to
  // 3 * num_markers x num_channels (allocates only when its size changes). Calls evaluate(pose).
  void marker_jacobian(std::span<const double> pose, Eigen::MatrixXd& out);

  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

// Derivative of layout marker `marker`'s lab position with respect to the local offset of its
// attachment `attachment` (skeleton units) given the frame's global transforms: 3x3, metres per unit
// (= scale * R_lab * weight * G_joint.rotation). For calibration.
Eigen::Matrix3d attachment_offset_jacobian(const Subject& subject, const RigidTransform* globals, int marker,
                                           int attachment);

// Standard cold-start pose: every channel 0 (clamped into its limits), then the root placed by a
// weighted rigid (Kabsch) fit of the rest-pose markers to the valid observed ones (markers near the
// root weigh most). The root rotation is set only when its rotation channels are three Euler axes;
// with fewer than 3 valid markers only the translation is fitted. `observed_lab` and `valid` hold one
// entry per layout marker; out holds num_channels values. No allocation.
void initial_pose(const Subject& subject, std::span<const Eigen::Vector3d> observed_lab,
                  std::span<const std::uint8_t> valid, std::span<double> out, SolveWorkspace& workspace);

// Solves one frame from `initial` (num_channels values, also the smoothness prior) into `solution`
// (may be the same array). observed_lab / valid: one entry per layout marker (lab metres; invalid
// entries are ignored). Frames with fewer than options.min_valid_markers valid markers are not solved
// (solution = clamped initial, solved = false). Throws kinrepair::Error when a size is wrong, the
// workspace was built for another subject or other frozen channels, or marker_weights has the wrong
// size. No allocation.
FrameSolve solve_frame(const Subject& subject, std::span<const Eigen::Vector3d> observed_lab,
                       std::span<const std::uint8_t> valid, std::span<const double> initial,
                       std::span<double> solution, const SolveOptions& options, SolveWorkspace& workspace);

struct SolveSummary {
  int frames = 0;
  int bridged_frames = 0;
  int unconverged_frames = 0;
  double marker_rms = 0.0;       // metres, over all valid samples of all frames
  double max_frame_rms = 0.0;    // metres
  // Metres: per frame (at most 1000, evenly spread) the lower quartile of the distances of its valid
  // markers from the solved ones, and the median of that over the frames. Spikes, swaps and shifted
  // markers, a minority in a frame, hardly move it; a subject that does not fit the take moves nearly
  // every marker (repair/subject_fit.h).
  double marker_distance_q25 = 0.0;
  double mean_iterations = 0.0;  // over solved frames (warm-up and cold-start extra work excluded)
  double seconds = 0.0;          // wall time of solve_take
  int threads = 0;
  int handovers = 0;             // chunks replaced by the chunk handover (SolveOptions::chunk_handover)
  // "5202 frames, marker RMS 1.23 mm (max frame 4.56 mm), 2.1 iterations/frame, 0 bridged,
  //  0 not converged, 0 chunks handed over, 0.84 s (6193 frames/s, 2 threads)"
  std::string to_string() const;
};

struct SolveResult {
  Motion motion;                     // the skeleton's channels per frame (radians / skeleton units)
  std::vector<double> rms;           // per frame, metres, over that frame's valid markers (0 when none)
  std::vector<int> iterations;       // per frame (0 for bridged frames)
  std::vector<std::uint8_t> flags;   // per frame, FrameFlag bits
  MarkerMatch match;                 // take column of each layout marker
  SolveSummary summary;
};

// Solves every frame of a take: labels matched with match_markers (options.allow_missing_markers),
// frames in fixed chunks in parallel, each chunk warm-started frame to frame from a cold start.
// Bridged frames (too few valid markers) get each channel linearly interpolated between the nearest
// solved frames before and after (held constant at the ends of the take; the initial pose when no
// frame is solvable). motion.frame_time = 1 / take.rate (0 when the rate is unknown).
// Throws kinrepair::Error for invalid options or subject, and for labels that do not match.
SolveResult solve_take(const Subject& subject, const MarkerTake& take, const SolveOptions& options = {});

// Same, but every frame is solved from `initial`'s pose of that frame (num_frames x num_channels of the
// take and skeleton; Error otherwise) instead of a chunk's cold start and the previous frame: for
// re-solving markers close to a known motion (the repair's final solve starts from the robust solve).
// The smoothness prior, when on, pulls toward that initial pose. No chunk handover.
SolveResult solve_take(const Subject& subject, const MarkerTake& take, const SolveOptions& options,
                       const Motion* initial);

// Same as the form above, solved in `initial`'s own storage: the result's motion is `initial` moved in
// and each frame overwritten by its solve (a frame's start is read before the frame is written, and no
// frame reads another's start), so a long take's motion is not held twice. The same result, bit for bit.
SolveResult solve_take(const Subject& subject, const MarkerTake& take, const SolveOptions& options,
                       Motion&& initial);

// Both of the above on a prebuilt model (SolveModel above) of the subject: the same result, bit for bit,
// without analysing the subject again, for callers that solve one subject several times. The model is
// shared by all the chunks and threads. initial may be null (the first form). Throws as those do, and
// kinrepair::Error when options.frozen_channels differ from the model's.
SolveResult solve_take(const SolveModel& model, const MarkerTake& take, const SolveOptions& options = {},
                       const Motion* initial = nullptr);

}  // namespace kinrepair
