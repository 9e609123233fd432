// The repair (Perepichka et al. 2019; repair/repair.h, docs/repair.md): the paper's method as a
// sequence of stages over one RepairState (repair_state.h). Each stage lives in its own file:
//
//   solve_ordinary, solve_reference   Y, Ŷ (X̂ = LBS(Ŷ, Z) follows it)              (here)
//   detect, relabel_swaps,            Algorithm 1 and the marker tests; label swaps   detect.cc, relabel.cc
//   resolve_swapped_spans,            given back; Ŷ again where they were wrong
//   refine_reference
//   find_intervals                    marked runs -> intervals (and what is left)     detect.cc
//   fill_intervals                    Algorithm 2, its checks, the refill passes       fill_stage.cc
//   add_relabelled_intervals,         relabelled samples; what must stay as it was    relabel.cc, restore.cc
//   restore_kept_samples
//   final solve                       Ȳ from the repaired markers                     (here)
#include "kinrepair/repair/repair.h"

#include <algorithm>
#include <chrono>

#include <fmt/format.h>

#include "kinrepair/core/error.h"
#include "repair/repair_state.h"
#include "kinrepair/subject/skinning.h"

namespace kinrepair {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

MarkerMatch match_layout(const Subject& subject, const MarkerTake& take) {
  MatchOptions mo;
  mo.allow_missing = true;
  MarkerMatch match = match_markers(subject.layout, take, mo);
  const int m = subject.layout.num_markers();
  if (static_cast<int>(match.missing.size()) == m) {
    throw Error(fmt::format("repair: none of the subject's {} markers is in the take ({})", m,
                            match.describe(subject.layout, take.labels)));
  }
  return match;
}

// Progress units: a take's worth of frames for every solve the repair may run.
std::int64_t progress_total(const RepairOptions& o, int frames) {
  return static_cast<std::int64_t>(frames) * (2 + o.refine_passes + o.refill_passes + (o.final_solve ? 1 : 0));
}

}  // namespace

RepairState::RepairState(const Subject& subject_in, const MarkerTake& input_in, const RepairOptions& options_in,
                         const KinematicReference& reference_in)
    : subject(subject_in),
      input(input_in),
      options(options_in),
      reference(reference_in),
      match(match_layout(subject_in, input_in)),
      main_joint(subject_in.layout.main_joints()),
      frames(input_in.num_frames()),
      markers(subject_in.layout.num_markers()),
      joints(subject_in.skeleton.num_joints()),
      progress(options_in.run.progress, progress_total(options_in, input_in.num_frames())),
      rebuilt(subject_in, ref.globals) {
  relabelled.take = RelabelledTake(input);
  layout_of_column.assign(static_cast<std::size_t>(input.num_markers()), -1);
  for (int k = 0; k < markers; ++k)
    if (match.take_column[k] >= 0) layout_of_column[match.take_column[k]] = k;
  // The columns the repair may change (only_markers / exclude_markers); an unknown label is an error.
  may_change.assign(static_cast<std::size_t>(input.num_markers()), options.only_markers.empty());
  auto columns_of = [&](const std::string& label) {
    std::vector<int> found;
    for (int c = 0; c < input.num_markers(); ++c)
      if (input.labels[c] == label || strip_subject_prefix(input.labels[c]) == label) found.push_back(c);
    if (found.empty()) throw Error(fmt::format("repair: marker \"{}\" (--markers / --exclude) is not in the take", label));
    return found;
  };
  for (const auto& label : options.only_markers)
    for (int c : columns_of(label)) may_change[c] = 1;
  for (const auto& label : options.exclude_markers)
    for (int c : columns_of(label)) may_change[c] = 0;
}

void solve_ordinary(RepairState& s, const Motion* user_solve, RepairResult& result) {
  SolveOptions plain = s.options.ordinary_solve;
  plain.num_threads = s.options.run.num_threads;
  plain.progress = s.progress.next(s.frames);
  SolveResult y = solve_take(s.subject, s.input, plain);
  result.input_solve = y.summary;
  if (user_solve == nullptr) {
    s.ordinary_channels = std::move(y.motion);
    s.ordinary = &s.ordinary_channels;
    return;
  }
  if (user_solve->num_frames != s.frames || user_solve->num_channels != s.subject.skeleton.num_channels()) {
    throw Error(fmt::format("repair: the given solve has {} frames x {} channels, the take and subject need {} x {}",
                            user_solve->num_frames, user_solve->num_channels, s.frames,
                            s.subject.skeleton.num_channels()));
  }
  s.ordinary = user_solve;
}

void solve_reference(RepairState& s) {
  RunContext run{s.options.run.num_threads, s.progress.next(s.frames)};
  s.ref = s.reference.solve(s.subject, s.input, s.match, s.ordinary, run);
  if (s.ref.globals.num_frames() != s.frames || s.ref.globals.num_joints() != s.joints)
    throw Error(fmt::format("repair: the reference \"{}\" returned {} frames x {} joints for a take of {} frames and a "
                            "skeleton of {} joints",
                            s.reference.name(), s.ref.globals.num_frames(), s.ref.globals.num_joints(), s.frames, s.joints));
  // Channels of another shape are none (the final solve then starts cold).
  if (s.ref.has_channels() &&
      (s.ref.channels.num_frames != s.frames || s.ref.channels.num_channels != s.subject.skeleton.num_channels()))
    s.ref.channels = Motion();
  if (!s.ref.rejected.empty() && (s.ref.rejected.num_frames() != s.frames || s.ref.rejected.num_columns() != s.markers))
    throw Error(fmt::format("repair: the reference \"{}\" returned its rejected samples in the wrong shape",
                            s.reference.name()));
}

void resolve_reference(RepairState& s, const MarkerTake& markers, double tolerance) {
  RunContext run{s.options.run.num_threads, s.progress.next(s.frames)};
  // The old trajectory is not read again, and the old channels are the new solve's start, solved in
  // place: neither is held through the solve beside the new one (1736 + 496 B per frame for cmu41).
  s.ref.globals = JointTrajectory();
  ReferenceSolve again = s.reference.resolve(s.subject, markers, std::move(s.ref.channels), tolerance, run);
  s.ref.globals = std::move(again.globals);
  s.ref.channels = std::move(again.channels);
}

namespace {

RepairResult run_repair(const Subject& subject, const MarkerTake& take, MarkerTake* lent, const RepairOptions& options,
                        const KinematicReference* reference, const Motion* user_solve) {
  const auto t_start = Clock::now();
  subject.validate();
  options.validate();
  const RobustSolveReference default_reference(options.robust);
  RepairState s(subject, take, options, reference != nullptr ? *reference : default_reference);
  s.lent = lent;
  RepairResult result;
  // Unused duplicates of a layout marker are left as they are too.
  result.untouched_markers = static_cast<int>(s.match.extra.size() + s.match.duplicates.size());
  for (int k : s.match.missing) result.missing_layout_markers.push_back(subject.layout.markers[k].label);
  result.reference_name = s.reference.name();
  result.reference_settings = s.reference.settings();

  auto t0 = Clock::now();
  solve_ordinary(s, user_solve, result);  // Y
  result.seconds.ordinary_solve = since(t0);

  t0 = Clock::now();
  solve_reference(s);  // Ŷ (and X̂, skinned from it where it is read)
  result.seconds.reference = since(t0);

  t0 = Clock::now();
  detect(s);
  relabel_swaps(s);
  resolve_swapped_spans(s);
  refine_reference(s);
  require_evidence(s);
  find_intervals(s, result);
  result.seconds.detect = since(t0);
  // Read by detection only: not held through the fill.
  s.marks.reason.release();
  s.marks.observed.release();
  s.marks.evidence.release();
  s.ref.rejected.release();
  s.relabelled.path_span.release();
  s.ordinary_channels = Motion();
  s.ordinary = nullptr;

  t0 = Clock::now();
  fill_intervals(s, result);
  add_relabelled_intervals(s, result);
  restore_kept_samples(s, result);
  result.seconds.fill = since(t0) - result.seconds.refill_solve;

  if (options.final_solve) {  // Ȳ
    t0 = Clock::now();
    // From the reference's pose of each frame when it has channels: the repaired markers are close to
    // it, so no cold starts (and no wrong minima) and few iterations.
    SolveOptions plain = options.ordinary_solve;
    plain.num_threads = options.run.num_threads;
    plain.progress = s.progress.next(s.frames);
    result.final = solve_take(subject, result.repaired, plain, s.ref.has_channels() ? &s.ref.channels : nullptr);
    result.seconds.final_solve = since(t0);
  }
  s.progress.finish();
  result.seconds.total = since(t_start);
  return result;
}

}  // namespace

RepairResult repair_take(const Subject& subject, const MarkerTake& take, const RepairOptions& options,
                         const KinematicReference* reference, const Motion* user_solve) {
  return run_repair(subject, take, nullptr, options, reference, user_solve);
}

RepairResult repair_take_lent(const Subject& subject, MarkerTake& take, const RepairOptions& options,
                              const KinematicReference* reference, const Motion* user_solve) {
  return run_repair(subject, take, &take, options, reference, user_solve);
}

}  // namespace kinrepair
