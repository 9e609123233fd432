// Detection (Algorithm 1 and the marker tests), the refinement passes and the interval finder.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "kinrepair/skeleton/forward_kinematics.h"
#include "repair/fill_steps.h"
#include "repair/repair_state.h"

namespace kinrepair {
namespace {

double rotation_angle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(((a * b.transpose()).trace() - 1.0) * 0.5, -1.0, 1.0);
  return std::acos(c);
}

// Algorithm 1: per frame and joint, 1 where Y and Ŷ disagree by the position or rotation bar (joints
// without markers are never marked).
FrameGrid<std::uint8_t> joint_disagreement(const RepairState& s) {
  const DetectOptions& d = s.options.detect;
  std::vector<std::uint8_t> joint_used(static_cast<std::size_t>(s.joints), 0);
  for (const auto& mk : s.subject.layout.markers)
    for (const auto& a : mk.attachments) joint_used[a.joint] = 1;
  const double pos_bar = d.joint_position_threshold_m / s.subject.lab.scale;  // skeleton units
  const double rot_bar = d.joint_rotation_threshold_deg * std::numbers::pi / 180.0;
  FrameGrid<std::uint8_t> out(s.frames, s.joints, 0);
  std::vector<RigidTransform> y(static_cast<std::size_t>(s.joints));  // Y of frame f (the same FK as joint_trajectory)
  for (int f = 0; f < s.frames; ++f) {
    forward_kinematics(s.subject.skeleton, s.ordinary->frame(f), y.data());
    for (int i = 0; i < s.joints; ++i) {
      if (!joint_used[i]) continue;
      const RigidTransform yh = s.ref.globals.at(f, i);
      out(f, i) = (yh.translation - y[i].translation).norm() >= pos_bar ||
                  rotation_angle(yh.rotation, y[i].rotation) >= rot_bar;
    }
  }
  return out;
}

// Each marker's far-from-reference bar: max(threshold, factor x its median |X - X̂| over the take).
std::vector<double> distance_bars(const RepairState& s) {
  const DetectOptions& d = s.options.detect;
  const RelabelledTake& take = s.take();
  std::vector<double> bar(static_cast<std::size_t>(s.markers), d.marker_distance_threshold_m);
  std::vector<double> dist;
  for (int k = 0; k < s.markers; ++k) {
    const int c = s.match.take_column[k];
    if (c < 0) continue;
    dist.clear();
    for (int f = 0; f < s.frames; ++f)
      if (take.valid(f, c)) dist.push_back((take.position(f, c) - s.rebuilt(f, k)).norm());
    if (dist.empty()) continue;
    auto mid = dist.begin() + static_cast<std::ptrdiff_t>(dist.size() / 2);
    std::nth_element(dist.begin(), mid, dist.end());
    bar[k] = std::max(d.marker_distance_threshold_m, d.marker_distance_factor * *mid);
  }
  return bar;
}

}  // namespace

void detect(RepairState& s) {
  const DetectOptions& d = s.options.detect;
  const RelabelledTake& take = s.take();
  const FrameGrid<std::uint8_t> joint_bad = joint_disagreement(s);
  Marks& marks = s.marks;
  marks.bad.assign(s.frames, s.markers, 0);
  marks.reason.assign(s.frames, s.markers, 0);
  marks.observed.assign(s.frames, s.markers, 0);
  marks.distance_bar = distance_bars(s);
  const FrameGrid<std::uint8_t>& given_back = s.relabelled.given_back;
  const FrameGrid<std::uint8_t>& rejected = s.ref.rejected;
  auto mark = [&](int f, int k, IntervalReason why) {
    marks.bad(f, k) = 1;
    marks.reason(f, k) = static_cast<std::uint8_t>(why);
  };
  for (int f = 0; f < s.frames; ++f) {
    for (int k = 0; k < s.markers; ++k) {
      const int c = s.match.take_column[k];
      if (c < 0) continue;
      marks.observed(f, k) = take.valid(f, c);
      if (!marks.observed(f, k)) {
        mark(f, k, IntervalReason::kMissing);
        continue;
      }
      if (s.options.gaps_only) continue;  // observed samples are never changed
      // A sample given back to its label (a swap) is judged by its distance alone: the reference's outlier
      // test and the ordinary solve's disagreement there came from the swap itself.
      const bool was_given_back = !given_back.empty() && given_back(f, k);
      if ((take.position(f, c) - s.rebuilt(f, k)).norm() >= marks.distance_bar[k] ||
          (!was_given_back && d.mark_outliers && !rejected.empty() && rejected(f, k))) {
        mark(f, k, IntervalReason::kFarFromReference);
        continue;
      }
      if (was_given_back) continue;
      for (const auto& a : s.subject.layout.markers[k].attachments) {
        if (joint_bad(f, a.joint)) {
          mark(f, k, IntervalReason::kJointDisagreement);
          break;
        }
      }
    }
  }
}

// Refinement: the reference solved again without the samples found missing, far or rejected (from its
// own pose of each frame), and detection repeated with it. The first robust solve still had to resist
// every bad marker at once; a marker swapped with a neighbour can pass the distance test and pull it.
void refine_reference(RepairState& s) {
  if (!s.ref.has_channels() || !s.reference.can_resolve()) return;
  const Relabelling& r = s.relabelled;
  for (int pass = 0; pass < s.options.refine_passes; ++pass) {
    MarkerTake cleaned = s.take().to_take();
    for (int f = 0; f < s.frames; ++f)
      for (int k = 0; k < s.markers; ++k) {
        // A span the path test gave back stays in: the reference was solved with the swap and sits wrong
        // there, so its distance test alone would keep the swapped marker out for good.
        const bool given_back_span = !r.path_span.empty() && r.path_span(f, k) && r.given_back(f, k);
        if (s.marks.bad(f, k) && !s.marks.is(f, k, IntervalReason::kJointDisagreement) && !given_back_span)
          cleaned.set_valid(f, s.match.take_column[k], false);
      }
    resolve_reference(s, cleaned, 0.0);
    detect(s);
  }
}

void find_intervals(const RepairState& s, RepairResult& result) {
  const RepairOptions& o = s.options;
  {
    IntervalFillOptions runs = o.fill;
    if (o.gaps_only) runs.padding_frames = runs.merge_gap_frames = 0;  // no interval covers a seen frame

    result.intervals = make_intervals(s.marks.bad, s.marks.reason, s.marks.observed, s.match.take_column, runs);
  }
  for (RepairInterval& iv : result.intervals) {
    const int k = s.layout_of_column[iv.marker];
    for (int f = iv.first; f <= iv.last; ++f)
      if (s.marks.bad(f, k)) iv.evidence |= s.marks.evidence(f, k);
    iv.confidence = interval_confidence(s, iv);
  }
  // Markers the user keeps out of the repair: no intervals (restored bit for bit at the end).
  if (std::find(s.may_change.begin(), s.may_change.end(), 0) != s.may_change.end()) {
    std::erase_if(result.intervals, [&](const RepairInterval& iv) { return !s.may_change[static_cast<std::size_t>(iv.marker)]; });
  }
  // Gaps too long to fill (RepairOptions::max_gap_*): left missing, listed apart.
  long limit = o.max_gap_frames > 0 ? o.max_gap_frames : 0;
  if (o.max_gap_s > 0 && s.input.rate > 0) {
    const long by_time = std::max(1L, std::lround(o.max_gap_s * s.input.rate));
    limit = limit > 0 ? std::min(limit, by_time) : by_time;
  }
  if (limit > 0) {
    std::vector<RepairInterval> kept;
    for (RepairInterval& iv : result.intervals)
      (iv.reason == IntervalReason::kMissing && iv.frames_missing > limit ? result.left_gaps : kept).push_back(iv);
    result.intervals = std::move(kept);
  }
}

}  // namespace kinrepair
