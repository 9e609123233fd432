// The repair's working state and its stages (private to the library). repair.cc runs the stages in
// the paper's order; each stage has its own file and reads and writes this one state.
//
// One index space: every per-sample grid here is per frame and *layout* marker (marker k is
// subject.layout.markers[k]); take columns appear only where the take itself is read or written
// (match.take_column[k], -1 for a layout marker the take lacks).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "kinrepair/core/frame_grid.h"
#include "kinrepair/core/marker_take.h"
#include "kinrepair/core/progress.h"
#include "kinrepair/repair/reference.h"
#include "kinrepair/repair/repair.h"
#include "kinrepair/subject/marker_layout.h"
#include "kinrepair/subject/subject.h"
#include "repair/rebuilt_markers.h"
#include "repair/relabelled_take.h"

namespace kinrepair {

// What detection found, per frame and layout marker.
struct Marks {
  FrameGrid<std::uint8_t> bad;       // 1: the sample is to be repaired
  FrameGrid<std::uint8_t> reason;    // its IntervalReason, where bad
  FrameGrid<std::uint8_t> observed;  // 1: the markers (X) had a sample there
  FrameGrid<std::uint8_t> evidence;  // EvidenceKind bits per sample, where marked (require_evidence)
  std::vector<double> distance_bar;  // per layout marker: the far-from-reference bar (metres)
  bool is(int f, int k, IntervalReason r) const { return bad(f, k) && reason(f, k) == static_cast<std::uint8_t>(r); }
};

// The label swaps given back to their labels (relabel.cc).
struct Relabelling {
  RelabelledTake take;                 // X with the swapped samples given back (as the input when none were)
  FrameGrid<std::uint8_t> given_back;  // 1 where a sample came back to its label (empty: relabelling off)
  FrameGrid<std::uint8_t> path_span;   // 1 where the path test gave back a span (both labels)
  long samples = 0;                    // samples given back, by both tests
  long path_samples = 0;               // of them, by the path test
};

struct RepairState {
  RepairState(const Subject& subject, const MarkerTake& input, const RepairOptions& options,
              const KinematicReference& reference);
  RepairState(const RepairState&) = delete;
  RepairState& operator=(const RepairState&) = delete;

  const Subject& subject;
  const MarkerTake& input;  // X as given
  // repair_take_lent: the same take, which the fill stage may use as its working copy (fill_stage.cc)
  // and gives back as it was before the stages after it read `input`.
  MarkerTake* lent = nullptr;
  const RepairOptions& options;
  const KinematicReference& reference;
  MarkerMatch match;                   // layout marker -> take column
  std::vector<int> layout_of_column;   // take column -> layout marker (-1: not in the layout)
  std::vector<int> main_joint;         // per layout marker (MarkerLayout::main_joints)
  std::vector<std::uint8_t> may_change;  // per take column: 0 for a marker kept out (only/exclude_markers)
  int frames = 0, markers = 0, joints = 0;
  ProgressParts progress;              // frames solved over every solve of the repair

  // Y as channels (the reference's distance ranges and detection do FK per frame): the ordinary solve's
  // own, or the user's solve.
  Motion ordinary_channels;
  const Motion* ordinary = nullptr;
  ReferenceSolve ref;                  // Ŷ (its globals), its channels and rejected samples
  RebuiltMarkers rebuilt;              // X̂ = LBS(Ŷ, Z), skinned from ref.globals where it is read
  Marks marks;
  Relabelling relabelled;

  // X as the stages after relabelling see it: the input, or the input with swaps given back (until the
  // fill, which makes its own unmarked take of it: fill_stage.cc).
  const RelabelledTake& take() const { return relabelled.take; }
};

// Stages, in the order repair_take runs them.
// Y: the ordinary solve (or the user's own), as s.ordinary; result.input_solve.
void solve_ordinary(RepairState& s, const Motion* user_solve, RepairResult& result);
// Ŷ from the reference (X̂ follows it).
void solve_reference(RepairState& s);
// Ŷ solved again from `markers` with the reference's resolve (each frame from its own pose).
void resolve_reference(RepairState& s, const MarkerTake& markers, double tolerance);
// Algorithm 1 and the marker tests: s.marks from Y, Ŷ, X̂ and X (detect.cc).
void detect(RepairState& s);
// Label swaps given back (path test, then per frame), and detection again when any was (relabel.cc).
void relabel_swaps(RepairState& s);
// The spans the path test gave back: Ŷ solved again where a given-back sample is still far (relabel.cc).
void resolve_swapped_spans(RepairState& s);
// RepairOptions::refine_passes: Ŷ solved again without the marked samples, detection again (detect.cc).
void refine_reference(RepairState& s);
// The evidence rule: marked seen samples without evidence of their own unmarked; marks.evidence
// (evidence.cc).
void require_evidence(RepairState& s);
// An interval's confidence from its evidence and, for a gap, its length and how much of the marker's
// body part stayed in view (evidence.cc).
double interval_confidence(const RepairState& s, const RepairInterval& iv);
// The marked runs as intervals, without the markers kept out and the gaps left for a person
// (result.intervals, result.left_gaps; detect.cc).
void find_intervals(const RepairState& s, RepairResult& result);
// Algorithm 2 over every interval, then the refill passes (fill_stage.cc); result.repaired.
void fill_intervals(RepairState& s, RepairResult& result);
// The relabelled samples no fill overwrote, as intervals of their own (relabel.cc).
void add_relabelled_intervals(const RepairState& s, RepairResult& result);
// What must stay as it was (gaps only, markers kept out, the review's left intervals) put back bit for
// bit; result.changed (restore.cc).
void restore_kept_samples(const RepairState& s, RepairResult& result);
// Its review step alone: the intervals of result below options.min_confidence (unless accepted) and
// those options.decisions reject moved to result.left_intervals, their samples of result.repaired put
// back from `input`; result.changed is not touched. Throws Error for a decision matching no interval.
void leave_reviewed_intervals(const MarkerTake& input, const RepairOptions& options, RepairResult& result);

}  // namespace kinrepair
