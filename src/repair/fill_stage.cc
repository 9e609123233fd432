// The fill stage (Algorithm 2 and what we added around it): for every interval, X̂ of its marker
// corrected (pose-dependent offsets, own-body alignment), the Hermite blend, then the donor and limb
// checks; then the refill passes, which solve the reference again from the filled markers and fill the
// long intervals again from it (RepairOptions::refill_passes).
#include <algorithm>
#include <chrono>
#include <limits>
#include <optional>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "repair/fill_steps.h"
#include "repair/repair_state.h"

namespace kinrepair {
namespace {

// The lent input (repair_take_lent) made the fill's `unmarked` take in its own storage: X's positions
// and validity (the relabelled take's, when swaps were given back) written over it, then its marked
// samples invalid; what was changed is kept to give the input back, bit for bit, when this goes (also
// when the fill throws).
class LentWorkingCopy {
 public:
  LentWorkingCopy(MarkerTake& input, const RelabelledTake& x) : take_(&input), valid_(input.valid_mask()) {
    if (!x.changed()) return;
    auto& pos = input.positions();
    positions_.reserve(x.moved_positions().size());
    for (const auto& [i, p] : x.moved_positions()) {
      positions_.emplace_back(i, pos[i]);
      pos[i] = p;
    }
    input.valid_mask() = x.valid_mask();
  }
  LentWorkingCopy(const LentWorkingCopy&) = delete;
  LentWorkingCopy& operator=(const LentWorkingCopy&) = delete;
  ~LentWorkingCopy() {
    take_->valid_mask() = std::move(valid_);
    for (const auto& [i, p] : positions_) take_->positions()[i] = p;
  }

 private:
  MarkerTake* take_;
  std::vector<std::uint8_t> valid_;                              // the input's own validity
  std::vector<std::pair<std::size_t, Eigen::Vector3d>> positions_;  // its own positions where X's differ
};

// What the checks read, built once: the take without its marked samples (no donor carries a swap or a
// spike), the layout's take columns, each column's main joint, the root's own markers.
struct CheckInputs {
  MarkerTake own_unmarked;
  const MarkerTake* lent = nullptr;  // the lent input, when it is `unmarked`
  const MarkerTake& unmarked() const { return lent != nullptr ? *lent : own_unmarked; }
  // X's validity, when X's positions are read from `unmarked` (the relabelled take moved into it, or the
  // lent input): the take is not held twice, and the fills read X only where a sample is observed and
  // unmarked, where the two agree.
  std::vector<std::uint8_t> x_valid;
  bool unmarked_is_x = false;
  std::vector<int> layout_columns;
  std::vector<int> joint_of_column;  // main joint of each take column (-1: not in the layout)
  std::vector<int> root_markers;     // the root's own layout markers (the limb check's hidden-pelvis rule)
};

CheckInputs check_inputs(RepairState& s, std::optional<LentWorkingCopy>& lent_copy) {
  CheckInputs in;
  const bool relabelled = s.relabelled.take.changed();
  MarkerTake* target = nullptr;
  if (s.lent != nullptr) {  // written over the input (given back at the end of the fill stage)
    in.x_valid = s.relabelled.take.valid_mask();
    lent_copy.emplace(*s.lent, s.relabelled.take);
    target = s.lent;
    in.lent = s.lent;
    in.unmarked_is_x = true;
  } else if (relabelled) {
    in.x_valid = s.relabelled.take.valid_mask();
    in.own_unmarked = s.relabelled.take.to_take();
    target = &in.own_unmarked;
    in.unmarked_is_x = true;
  } else {
    in.own_unmarked = s.input;
    target = &in.own_unmarked;
  }
  // X is read from `unmarked` from here on: its changes over the input are not held beside it.
  s.relabelled.take.clear();
  const MarkerTake& x = *target;
  for (int f = 0; f < s.frames; ++f)
    for (int k = 0; k < s.markers; ++k)
      if (s.match.take_column[k] >= 0 && s.marks.bad(f, k)) target->set_valid(f, s.match.take_column[k], false);
  in.joint_of_column.assign(static_cast<std::size_t>(x.num_markers()), -1);
  for (int k = 0; k < s.markers; ++k) {
    if (s.match.take_column[k] >= 0) {
      in.layout_columns.push_back(s.match.take_column[k]);
      in.joint_of_column[s.match.take_column[k]] = s.main_joint[k];
    }
    if (s.main_joint[k] == 0) in.root_markers.push_back(k);
  }
  return in;
}

// One marker's column of X̂, its marks and (when rotation_k is sized) its main joint's rotation in lab axes.
void load_column(const RepairState& s, int k, std::vector<Eigen::Vector3d>& rebuilt_k, std::vector<std::uint8_t>& bad_k,
                 std::vector<Eigen::Matrix3d>& rotation_k) {
  for (int f = 0; f < s.frames; ++f) {
    rebuilt_k[f] = s.rebuilt(f, k);
    bad_k[f] = s.marks.bad(f, k);
    if (!rotation_k.empty()) rotation_k[f] = s.subject.lab.rotation * s.ref.globals.at(f, s.main_joint[k]).rotation;
  }
}

// One fill pass over `intervals` into `out` (a copy of X); `refilled` picks the intervals filled again
// in a refill pass (the first pass fills all), the others taking `previous_intervals` and their
// samples `kept_fill` (in interval order).
template <typename Refilled>
void fill_pass(const RepairState& s, const MarkerTake& x, const CheckInputs* checks, std::vector<RepairInterval>& intervals, bool first_pass,
               int refill_from_frames,
               Refilled refilled, const std::vector<Eigen::Vector3d>& kept_fill,
               const std::vector<RepairInterval>& previous_intervals,
               MarkerTake& out) {
  const IntervalFillOptions& o = s.options.fill;
  const Skeleton& skeleton = s.subject.skeleton;
  const int n = s.frames, m = s.markers;
  const bool pose_offsets = o.pose_offset_ridge > 0 && o.blend != BlendKind::kNone;
  // The pose-dependent offsets of every marker with an interval to fill, fitted in parallel (the models
  // are small; each is applied to its marker's X̂ column as the loop below reaches it).
  std::vector<PoseOffsetModel> pose_models(static_cast<std::size_t>(m));
  if (pose_offsets) {
    std::vector<int> with_intervals;
    for (const auto& iv : intervals)
      if ((first_pass || refilled(iv)) && (with_intervals.empty() || with_intervals.back() != s.layout_of_column[iv.marker]))
        with_intervals.push_back(s.layout_of_column[iv.marker]);
    tbb::task_arena arena(s.options.run.num_threads > 0 ? s.options.run.num_threads : tbb::task_arena::automatic);
    arena.execute([&] {
      tbb::parallel_for(0, static_cast<int>(with_intervals.size()), [&](int i) {
        const int k = with_intervals[static_cast<std::size_t>(i)];
        std::vector<Eigen::Vector3d> rebuilt_k(static_cast<std::size_t>(n));
        std::vector<std::uint8_t> bad_k(static_cast<std::size_t>(n));
        std::vector<Eigen::Matrix3d> rotation_k(static_cast<std::size_t>(n));
        load_column(s, k, rebuilt_k, bad_k, rotation_k);
        pose_models[static_cast<std::size_t>(k)] =
            fit_pose_offset_model(skeleton, s.ref.globals, s.main_joint[k], rotation_k, x, s.match.take_column[k], bad_k,
                                  rebuilt_k, o.pose_offset_ridge, o.pose_offset_reach);
      });
    });
  }
  std::vector<Eigen::Vector3d> rebuilt_column(static_cast<std::size_t>(n));
  std::vector<std::uint8_t> bad_column(static_cast<std::size_t>(n));
  // The reference's rotation of each marker's main joint, in lab axes (IntervalFillOptions::blend_in_joint_frame).
  std::vector<Eigen::Matrix3d> rotation_column;
  if (o.blend_in_joint_frame) rotation_column.resize(static_cast<std::size_t>(n));
  std::vector<RigidTransform> pose(static_cast<std::size_t>(skeleton.num_joints()));
  int current = -1;
  std::size_t kept_at = 0;
  std::vector<BridgeValidation> bridges(intervals.size());
  std::vector<ObservedSpeed> observed;  // per take column (LimbCheckInputs::observed_speed)
  if (checks != nullptr && o.speed_check_factor > 0) {
    // Per bone: the fastest any of its markers moved where seen, over all their pairs of frames (a
    // marker seen only in a slow part of the take moves as fast as its bone mates elsewhere).
    const std::vector<ObservedSpeed> own = observed_speeds(checks->unmarked());
    observed.assign(own.size(), ObservedSpeed{});
    const std::vector<int>& joint = checks->joint_of_column;
    for (std::size_t a = 0; a < own.size(); ++a)
      for (std::size_t b = 0; b < own.size(); ++b)
        if (a == b || (joint[a] >= 0 && joint[a] == joint[b])) {
          observed[a].fastest = std::max(observed[a].fastest, own[b].fastest);
          observed[a].pairs += own[b].pairs;
        }
  }
  for (std::size_t i = 0; i < intervals.size(); ++i) {
    RepairInterval& iv = intervals[i];
    if (!first_pass && !refilled(iv)) {
      iv = previous_intervals[i];
      for (int f = iv.first; f <= iv.last; ++f) out.set(f, iv.marker, kept_fill[kept_at++]);
      continue;
    }
    const int k = s.layout_of_column[iv.marker];
    if (k != current) {
      load_column(s, k, rebuilt_column, bad_column, rotation_column);
      // X̂ corrected where the fills read it: this marker's intervals (they come together) and the frames
      // their borders, border velocities and border search may reach. First its pose-dependent offset,
      // then the own-body alignment.
      const PoseOffsetModel& model = pose_models[static_cast<std::size_t>(k)];
      const std::vector<int> pose_joints = pose_read_joints(skeleton, model.joints, s.main_joint[k]);
      const bool align = o.blend != BlendKind::kNone && o.body_fit_min_markers > 0;
      std::vector<int> companions;  // the other layout markers on its main joint
      if (align)
        for (int q = 0; q < m; ++q)
          if (q != k && s.main_joint[q] == s.main_joint[k] && s.match.take_column[q] >= 0) companions.push_back(q);
      const int margin = o.search_window + 3;
      int next = 0;  // the first frame not corrected yet (the intervals come in order)
      for (std::size_t e = i; e < intervals.size() && intervals[e].marker == iv.marker; ++e) {
        const int from = std::max(next, intervals[e].first - margin);
        const int to = std::min(n - 1, intervals[e].last + margin);
        if (!model.empty())
          for (int f = from; f <= to; ++f) {
            read_pose(s.ref.globals, f, pose_joints, pose.data());
            rebuilt_column[f] += s.subject.lab.rotation * pose[s.main_joint[k]].rotation * model.local_offset(skeleton, pose.data());
          }
        if (align)
          align_to_own_body(x, s.match.take_column, companions, s.rebuilt, s.marks.bad, from, to, o, rebuilt_column,
                            rotation_column);
        next = std::max(next, to + 1);
      }
      current = k;
    }
    fill_interval(x, rebuilt_column, iv.marker, bad_column, iv, o, s.input.rate, out,
                  o.blend_in_joint_frame ? &rotation_column : nullptr);
    iv.fill = blend_name(o.blend);
    if (checks == nullptr) continue;
    if (o.donor_check_m > 0 && o.blend != BlendKind::kNone)
      check_fill_against_donors(checks->unmarked(), checks->layout_columns, iv, o, out, &checks->joint_of_column);
    if (o.limb_check_factor > 0 && o.blend != BlendKind::kNone && iv.reason == IntervalReason::kMissing &&
        iv.fill == blend_name(o.blend))
      check_unobserved_limb({s.subject, s.ref.globals, checks->unmarked(), s.match.take_column, checks->root_markers,
                             s.reference.traits().guessed_root_below, observed.empty() ? nullptr : &observed,
                             iv.last - iv.first + 1 >= refill_from_frames},
                            k, iv, o, out, &bridges[i]);
  }
  if (checks == nullptr || o.filled_neighbours_factor <= 0 || o.blend == BlendKind::kNone) return;
  MarkerTake filled = out;
  const NeighbourBones bones{checks->joint_of_column, skeleton};
  for (std::size_t i = 0; i < intervals.size(); ++i) {
    RepairInterval& iv = intervals[i];
    if (iv.reason != IntervalReason::kMissing || iv.fill != blend_name(o.blend)) continue;
    check_filled_neighbours(checks->unmarked(), checks->layout_columns, iv, bridges[i], o, filled, out, &bones);
  }
}

}  // namespace

void fill_intervals(RepairState& s, RepairResult& result) {
  const RepairOptions& o = s.options;
  std::optional<LentWorkingCopy> lent_copy;  // declared first: gives the input back after `checks` goes
  std::optional<CheckInputs> checks;
  if (o.fill.donor_check_m > 0 || o.fill.limb_check_factor > 0 || o.fill.distance_constraint_max_spread_m > 0)
    checks = check_inputs(s, lent_copy);
  // What the fills read of X: `unmarked` has X's positions when it was made from X, and the samples it
  // no longer counts valid (the marked ones) are those the fills skip. Without the checks: X itself.
  const bool x_in_unmarked = checks && checks->unmarked_is_x;
  MarkerTake own_x;
  if (!x_in_unmarked && s.take().changed()) own_x = s.take().to_take();
  const MarkerTake& x = x_in_unmarked ? checks->unmarked() : s.take().changed() ? own_x : s.input;
  // A refill pass fills again only the intervals this long; the others keep the previous pass's fill.
  auto refilled = [&](const RepairInterval& iv) { return iv.last - iv.first + 1 >= o.refill_min_frames; };
  const std::vector<RepairInterval> detected = result.intervals;
  int passes = 1;
  if (o.fill.blend != BlendKind::kNone && s.ref.has_channels() && s.reference.can_resolve() &&
      std::any_of(detected.begin(), detected.end(), refilled))
    passes += o.refill_passes;
  result.refill_passes = passes - 1;
  // The previous pass's intervals, and its output in those it does not fill again (in interval order):
  // not a whole copy of the take.
  std::vector<RepairInterval> previous_intervals;
  std::vector<Eigen::Vector3d> kept_fill;
  for (int pass = 0; pass < passes; ++pass) {
    if (pass > 0) {
      const auto t1 = std::chrono::steady_clock::now();
      resolve_reference(s, result.repaired, o.refill_tolerance);
      result.seconds.refill_solve += std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
      kept_fill.clear();
      for (std::size_t i = 0; i < detected.size(); ++i)
        if (!refilled(detected[i]))
          for (int f = result.intervals[i].first; f <= result.intervals[i].last; ++f)
            kept_fill.push_back(result.repaired.position(f, result.intervals[i].marker));
      previous_intervals = std::move(result.intervals);
      result.intervals = detected;
    }
    result.repaired = x;
    if (checks && checks->unmarked_is_x) result.repaired.valid_mask() = checks->x_valid;
    // The intervals a later pass fills again (the speed check's stand-ins): none in the last pass.
    const int refill_from = pass + 1 < passes ? o.refill_min_frames : std::numeric_limits<int>::max();
    fill_pass(s, x, checks ? &*checks : nullptr, result.intervals, pass == 0, refill_from, refilled, kept_fill, previous_intervals,
              result.repaired);
    // After every pass: the refill pass's reference is solved from the constrained fills.
    if (checks)
      constrain_fills_to_neighbour_distances(checks->unmarked(), checks->layout_columns, checks->joint_of_column,
                                             result.intervals, o.fill, o.run.num_threads, result.repaired);
  }
}

}  // namespace kinrepair
