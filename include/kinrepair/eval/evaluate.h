// The evaluation harness: runs repair methods on the same corrupted takes and scores them against the
// clean take (the format of the paper's results table, ../shared/reference/algorithms.md section 5).
//
// Scores, pooled over every corrupted take given (one per seed), never averaged per take:
//   dpos_cm   mean Euclidean distance, in cm, between the repaired and the clean position over the
//             corrupted marker-frames (the samples of the truth's intervals; clean-take gaps are not
//             truth and are not scored).
//   drot_deg  mean geodesic angle, in degrees, acos((tr(R_clean^T R) - 1) / 2), between the global
//             rotations of the solve of the repaired markers and of the solve of the clean markers,
//             over every (frame, joint) pair of the frames that hold at least one corrupted sample and
//             the joints that have rotation channels (the root included). Both solves are solve_take
//             with default SolveOptions (plain least squares), layout markers absent from the take
//             allowed, every frame started from the clean take's cold solve (degrees of freedom that
//             the markers leave open stay put instead of wandering along the warm-start chain; the
//             clean markers score exactly 0); the clean take is solved once. Per bucket / kind: the
//             frames that hold a corrupted sample of that bucket / kind.
//   unrepaired  share of the corrupted samples that the method left invalid. Those are scored (for
//             dpos and as input to the solve) as the marker's nearest valid sample in time in the
//             repaired take (the earlier one on ties); a marker valid nowhere takes, per frame, the
//             centroid of the valid markers of that frame (of the nearest frame with one when none is).
//   seconds   wall time of the method's repair() calls, summed over the takes (not the scoring solves).
// Buckets: the gap buckets of corrupt.h (short, medium, long), over gap samples only. Kinds: gap, swap,
// spike, shift, noise.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "kinrepair/core/marker_take.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/eval/method.h"
#include "kinrepair/skeleton/skeleton.h"
#include "kinrepair/skeleton/transform.h"
#include "kinrepair/solve/solver.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

struct EvalOptions {
  int num_threads = 0;  // for the solves and the methods (0: all hardware threads)
  SolveOptions solve;   // of the scoring solves (num_threads and allow_missing_markers are set by the harness)
  // evaluate: progress in runs of a method on a corrupted take, each one counted once scored (total =
  // methods x corruptions; in order: every corruption of the first method, then the next method...).
  ProgressCallback progress;
};

// Sums of one table cell (the whole row, one bucket or one kind).
struct ScoreCell {
  long samples = 0;           // corrupted marker-frames
  long unrepaired = 0;        // of them left invalid by the method
  double dpos_sum_m = 0.0;    // sum of distances, metres
  long rotation_pairs = 0;    // (frame, joint) pairs
  double drot_sum_rad = 0.0;  // sum of angles, radians
  // Means; NaN when there is nothing to average.
  double dpos_cm() const;
  double drot_deg() const;
  double unrepaired_share() const;
};

inline constexpr std::array<GapBucket, 3> kScoredBuckets = {GapBucket::kShort, GapBucket::kMedium, GapBucket::kLong};

// What a method did to the samples it should have left alone, and which samples it changed at all.
// A sample is changed when the method's output differs from the corrupted input there: a position moved
// by more than kChangedBar_m, a missing sample made valid, or a valid one removed.
struct DamageScore {
  static constexpr double kChangedBar_m = 1e-6;
  static constexpr double kMovedBar_m = 0.005;  // "moved": more than 5 mm
  long clean_samples = 0;        // valid in the corrupted take and not corrupted
  long clean_changed = 0;        // of them changed
  long clean_moved = 0;          // of them moved by more than 5 mm
  double clean_moved_sum_m = 0;  // the sum of those moves
  long corrupted_changed = 0;    // corrupted samples changed
  std::array<long, kNumCorruptionKinds> kind_changed{};  // per corruption kind
  // Percent of the clean samples moved by more than 5 mm; mean of those moves in mm; the share of the
  // changed samples that were corrupted (precision); NaN when there is nothing to divide.
  double clean_moved_pct() const;
  double clean_moved_mean_mm() const;
  double precision() const;
};

struct MethodScore {
  std::string method;
  ScoreCell all;
  std::array<ScoreCell, 3> buckets;                    // short, medium, long (gap samples)
  std::array<ScoreCell, kNumCorruptionKinds> kinds;  // gap, swap, spike, shift, noise
  DamageScore damage;
  double seconds = 0.0;
  int takes = 0;
  // Share of kind k's corrupted samples the method changed (detection recall); NaN without any.
  double recall(int kind) const;
};

// The clean take's solve, computed once and reused for every method and seed.
struct CleanReference {
  const MarkerTake* clean = nullptr;
  const Subject* subject = nullptr;        // null: no rotation scores
  std::vector<RigidTransform> globals;     // frame-major, frames x joints, of the clean solve
  Motion motion;                           // its channels: every scoring solve starts from them
  std::vector<int> rotation_joints;        // joints with rotation channels
  double seconds = 0.0;                    // time of the clean solve
};
// Throws kinrepair::Error when the subject's markers do not match the take (solve_take's errors).
CleanReference make_clean_reference(const MarkerTake& clean, const Subject* subject, const EvalOptions& options = {});

// The repaired take with its invalid corrupted samples held as described in the file comment.
// `unrepaired` (optional) receives their number. Other invalid samples stay invalid.
MarkerTake complete_for_scoring(const MarkerTake& repaired, const std::vector<CorruptedInterval>& intervals,
                                long* unrepaired = nullptr);

// Scores one repaired take of `corruption` into `score` (adds to its sums; takes += 1; seconds untouched).
// Throws kinrepair::Error when the repaired take's size differs from the clean take's.
void score_repair(const CleanReference& reference, const Corruption& corruption, const MarkerTake& repaired,
                  const EvalOptions& options, MethodScore& score);

struct EvalReport {
  std::vector<MethodScore> rows;  // in the order of the methods given
  double clean_solve_seconds = 0.0;
  bool rotations = false;         // drot computed (a subject was given)
};

// Runs every method on every corruption (each method gets the same corrupted takes) and scores them.
// `subject` may be null (no drot; methods that need one then throw). Errors of a method propagate
// with its name.
EvalReport evaluate(const MarkerTake& clean, const Subject* subject, const std::vector<Corruption>& corruptions,
                    const std::vector<RepairMethodPtr>& methods, const EvalOptions& options = {});

// The JSON form of a report (`eval --json`) is written by the CLI (src/eval/report_json.h).

// Markdown tables: the main one (method, dpos, drot, unrepaired, and seconds unless !with_seconds),
// dpos / drot per bucket, and per kind. Without seconds the text depends only on the inputs and seeds.
std::string report_to_markdown(const EvalReport& report, bool with_seconds = true);

}  // namespace kinrepair
