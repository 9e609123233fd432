// The evidence rule: an observed sample is replaced only where the take itself shows it wrong.
//
// Detection marks a seen sample when the model disagrees with it (far from X̂, rejected by the robust
// reference, a joint of the ordinary solve off the reference's). On clean takes that alone moved
// 0.4-2.7 % of the good samples by more than 5 mm: a knee marker in deep flexion is where the model
// does not expect it, but its distance to the thigh marker on the same bone is as constant as ever.
// So a marked seen sample stays marked only with evidence of its own, near it in time:
//   - rigid distance: its distances to markers it keeps a near-constant distance to over the take are
//     broken (two of them, or the one such neighbour in view), the model's place for it mends the
//     break, and the break is the marker's rather than the neighbour's (the one of the two with more
//     broken distances of its own; on a tie the one farther from the model);
//   - jump: it leaves the path of its frames either side by more than the acceleration a body makes
//     (the edges of a spike or a shift); and a stretch of the path between a step off and the step
//     back (a shifted marker, a ghost) is marked whole when detection marked any of it;
//   - swap: it was given back from another label;
//   - far from the model, for a marker that keeps a constant distance to no other marker of the take
//     (a lone marker, where the distances can say nothing): farther than far_factor times its
//     detection bar. One whose rigid neighbours are only out of view gets no such evidence: there the
//     reference guesses its body part too (a foot leaving the volume).
// The robust reference's rejection is recorded (an interval's evidence lists it) but is not enough
// alone. Gaps are always filled. docs/repair.md ("Evidence and confidence").
#include <algorithm>
#include <cmath>

#include "repair/repair_state.h"

namespace kinrepair {
namespace {

// The evidence that lets a seen sample be replaced (outlier and missing are not among it).
constexpr std::uint32_t kOwnEvidence = kEvidenceRigidDistance | kEvidenceJump | kEvidenceSwap | kEvidenceFarFromModel;

struct RigidNeighbour {
  int other;      // layout marker
  double length;  // median distance over the take (metres)
  double bar;     // a distance further than this from `length` is broken
};

double median_of(std::vector<double>& v) {
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Per layout marker: the markers it keeps a near-constant distance to where both are seen (median and
// median absolute deviation over up to 20,000 frames of the take).
std::vector<std::vector<RigidNeighbour>> rigid_neighbours(const RepairState& s, const EvidenceOptions& o) {
  const RelabelledTake& take = s.take();
  const int stride = std::max(1, s.frames / 20000);
  std::vector<std::vector<RigidNeighbour>> out(static_cast<std::size_t>(s.markers));
  std::vector<double> d;
  for (int a = 0; a < s.markers; ++a) {
    const int ca = s.match.take_column[a];
    if (ca < 0) continue;
    for (int b = a + 1; b < s.markers; ++b) {
      const int cb = s.match.take_column[b];
      if (cb < 0) continue;
      d.clear();
      for (int f = 0; f < s.frames; f += stride)
        if (take.valid(f, ca) && take.valid(f, cb)) d.push_back((take.position(f, ca) - take.position(f, cb)).norm());
      if (d.size() < 20) continue;
      const double length = median_of(d);
      for (double& x : d) x = std::abs(x - length);
      const double spread = 1.4826 * median_of(d);
      if (spread > o.rigid_spread_m) continue;
      const double bar = std::max(o.rigid_break_m, o.rigid_break_factor * spread);
      out[a].push_back({b, length, bar});
      out[b].push_back({a, length, bar});
    }
  }
  return out;
}

}  // namespace

void require_evidence(RepairState& s) {
  const EvidenceOptions& o = s.options.evidence;
  Marks& marks = s.marks;
  const RelabelledTake& take = s.take();
  const int n = s.frames, m = s.markers;
  marks.evidence.assign(n, m, 0);
  for (int f = 0; f < n; ++f)
    for (int k = 0; k < m; ++k)
      if (marks.bad(f, k) && !marks.observed(f, k)) marks.evidence(f, k) = kEvidenceMissing;
  if (s.options.gaps_only) return;  // only gaps were marked

  const std::vector<std::vector<RigidNeighbour>> rigid = rigid_neighbours(s, o);
  const FrameGrid<std::uint8_t>& given_back = s.relabelled.given_back;
  const FrameGrid<std::uint8_t>& rejected = s.ref.rejected;
  auto column = [&](int k) { return s.match.take_column[k]; };
  auto seen = [&](int f, int k) { return column(k) >= 0 && take.valid(f, column(k)); };
  auto at = [&](int f, int k) -> const Eigen::Vector3d& { return take.position(f, column(k)); };

  // Evidence per marked seen sample.
  const double accel_bar = o.jump_accel_m_per_s2 / (s.input.rate > 0 ? s.input.rate * s.input.rate : 120.0 * 120.0);
  std::vector<int> broken(static_cast<std::size_t>(m)), in_view(static_cast<std::size_t>(m));
  std::vector<double> model_ratio(static_cast<std::size_t>(m));
  std::vector<Eigen::Vector3d> model_at(static_cast<std::size_t>(m));
  // A seen sample's offset from the midpoint of its frames either side (its "kink"); false when one of
  // the three is unseen.
  auto kink = [&](int f, int k, Eigen::Vector3d& v) {
    if (f <= 0 || f + 1 >= n || !seen(f - 1, k) || !seen(f, k) || !seen(f + 1, k)) return false;
    v = at(f, k) - 0.5 * (at(f - 1, k) + at(f + 1, k));
    return true;
  };
  Eigen::Vector3d kink_at;
  for (int f = 0; f < n; ++f) {
    bool any = false;
    for (int k = 0; k < m && !any; ++k) any = marks.bad(f, k) && marks.observed(f, k);
    if (!any) continue;
    // Rigid distances of this frame: each broken pair counted for both, then blamed on one.
    std::fill(broken.begin(), broken.end(), 0);
    std::fill(in_view.begin(), in_view.end(), 0);
    for (int a = 0; a < m; ++a) {
      if (!seen(f, a)) continue;
      model_at[a] = s.rebuilt(f, a);
      model_ratio[a] = (at(f, a) - model_at[a]).norm() / std::max(1e-9, marks.distance_bar[a]);
      for (const RigidNeighbour& r : rigid[a]) {
        if (r.other < a || !seen(f, r.other)) continue;
        ++in_view[a];
        ++in_view[r.other];
        if (std::abs((at(f, a) - at(f, r.other)).norm() - r.length) > r.bar) {
          ++broken[a];
          ++broken[r.other];
        }
      }
    }
    for (int a = 0; a < m; ++a) {
      if (!(marks.bad(f, a) && marks.observed(f, a))) continue;
      std::uint8_t e = 0;
      // One broken distance of several in view is no evidence on its own (a wrist marker's distance to
      // the forearm's changes as it turns); two, or the only one, are.
      if (broken[a] >= 2 || (broken[a] == 1 && in_view[a] == 1)) {
        const double mine = static_cast<double>(broken[a]) / in_view[a];
        for (const RigidNeighbour& r : rigid[a]) {
          const int b = r.other;
          const double off = seen(f, b) ? std::abs((at(f, a) - at(f, b)).norm() - r.length) : 0.0;
          if (off <= r.bar) continue;
          // The model's place for the marker must mend the distance: a break it does not mend says the
          // model is off there too, and its fill would be no better than the sample.
          if (std::abs((model_at[a] - at(f, b)).norm() - r.length) > 0.5 * off) continue;
          const double theirs = static_cast<double>(broken[b]) / in_view[b];
          if (mine > theirs || (mine == theirs && model_ratio[a] >= model_ratio[b])) {
            e |= kEvidenceRigidDistance;
            break;
          }
        }
      }
      if (kink(f, a, kink_at) && kink_at.norm() > accel_bar) e |= kEvidenceJump;
      if (!given_back.empty() && given_back(f, a)) e |= kEvidenceSwap;
      if (rigid[a].empty() && model_ratio[a] >= o.far_factor) e |= kEvidenceFarFromModel;
      if (!rejected.empty() && rejected(f, a)) e |= kEvidenceOutlier;
      marks.evidence(f, a) = e;
    }
  }

  // Steps: where a marker's path jumps by a step between two frames (its kinks there are large and
  // opposite, x(f) - midpoint = ±d/2 on either side). Two steps at most bracket_s apart with every
  // sample between them seen bracket a displaced stretch (a spike, a ghost, a shifted marker); when
  // detection marked any sample inside, the whole stretch is marked, with jump evidence: the model
  // may have accepted its ends, the path says where it starts and stops.
  if (o.bracket_s > 0 && o.enabled) {
    const int max_len = std::max(1, static_cast<int>(std::lround(o.bracket_s * (s.input.rate > 0 ? s.input.rate : 120.0))));
    // A step between f-1 and f: kinks -d/2 at f-1 and +d/2 at f. A stretch is bracketed by a step and
    // the step back (its kink opposite, of a like size): the marker went off and came back.
    struct Step {
      int frame;
      Eigen::Vector3d kink;  // +d/2
    };
    std::vector<Step> steps;
    for (int k = 0; k < m; ++k) {
      if (column(k) < 0) continue;
      steps.clear();
      Eigen::Vector3d before = Eigen::Vector3d::Zero(), here = Eigen::Vector3d::Zero();
      bool had = false;
      for (int f = 1; f < n; ++f) {
        const bool now = kink(f, k, here) && here.norm() > accel_bar;
        if (had && now && before.dot(here) < -0.5 * before.norm() * here.norm()) steps.push_back({f, here});
        had = now;
        before = here;
      }
      for (std::size_t i = 0; i < steps.size(); ++i) {
        const Step& in = steps[i];
        // The way back is the next step of a like size (smaller ones, the body's own jolts, are passed
        // over); another step as large in between and the stretch is no simple excursion (a spike of
        // frames each moved its own way is left to the per-sample tests).
        const double a = in.kink.norm();
        for (std::size_t j = i + 1; j < steps.size() && steps[j].frame - in.frame <= max_len; ++j) {
          const Step& back = steps[j];
          const double b = back.kink.norm();
          if (b < 0.5 * a) continue;
          if (!(in.kink.dot(back.kink) < -0.8 * a * b && b < 2.0 * a)) break;
          const int first = in.frame, last = back.frame - 1;  // the stretch
          bool marked = false, all_seen = true;
          for (int f = first; f <= last; ++f) {
            marked = marked || (marks.bad(f, k) && marks.observed(f, k));
            all_seen = all_seen && seen(f, k);
          }
          if (marked && all_seen)
            for (int f = first; f <= last; ++f) {
              if (!marks.bad(f, k)) {
                marks.bad(f, k) = 1;
                marks.reason(f, k) = static_cast<std::uint8_t>(IntervalReason::kFarFromReference);
              }
              marks.evidence(f, k) |= kEvidenceJump;
            }
          i = j;  // the way back starts no excursion of its own
          break;
        }
      }
    }
  }

  if (!o.enabled) return;
  // A marked seen sample stays marked when a marked sample of the same run, at most dilate_frames away,
  // has evidence enough (the tests see the edges of a spike or a shift better than its middle).
  std::vector<int> near(static_cast<std::size_t>(n));
  for (int k = 0; k < m; ++k) {
    if (column(k) < 0) continue;
    const int far_away = n + o.dilate_frames + 1;
    int last = -far_away;  // distance to the last sample with evidence in the current run, forward
    for (int f = 0; f < n; ++f) {
      if (!marks.bad(f, k)) {
        last = -far_away;
        continue;
      }
      if (marks.observed(f, k) && (marks.evidence(f, k) & kOwnEvidence)) last = f;
      near[f] = f - last;
    }
    last = 2 * n + far_away;
    for (int f = n - 1; f >= 0; --f) {
      if (!marks.bad(f, k)) {
        last = 2 * n + far_away;
        continue;
      }
      if (marks.observed(f, k) && (marks.evidence(f, k) & kOwnEvidence)) last = f;
      near[f] = std::min(near[f], last - f);
      if (marks.observed(f, k) && near[f] > o.dilate_frames) marks.bad(f, k) = 0;
    }
  }
}

double interval_confidence(const RepairState& s, const RepairInterval& iv) {
  const int k = s.layout_of_column[iv.marker];
  const Marks& marks = s.marks;
  // Seen samples replaced: how strong their evidence is, and how much of the interval has it directly.
  int seen_marked = 0, direct = 0;
  // Missing samples filled: how much of the gap the marker's own body part stayed in view.
  int missing = 0, supported = 0;
  for (int f = iv.first; f <= iv.last; ++f) {
    if (!marks.bad(f, k)) continue;
    if (marks.observed(f, k)) {
      ++seen_marked;
      direct += (marks.evidence(f, k) & kOwnEvidence) != 0;
      continue;
    }
    ++missing;
    for (int j = 0; j < s.markers; ++j) {
      const int c = s.match.take_column[j];
      if (j == k || c < 0 || s.main_joint[j] != s.main_joint[k] || !s.take().valid(f, c) || marks.bad(f, j)) continue;
      ++supported;
      break;
    }
  }
  double confidence = 1.0;
  if (seen_marked > 0) {
    // Each kind of evidence is one more independent sign that the samples were wrong.
    double doubt = 1.0;
    if (iv.evidence & kEvidenceSwap) doubt *= 0.1;
    if (iv.evidence & kEvidenceJump) doubt *= 0.2;
    if (iv.evidence & kEvidenceRigidDistance) doubt *= 0.2;
    if (iv.evidence & kEvidenceFarFromModel) doubt *= 0.4;
    if (iv.evidence & kEvidenceOutlier) doubt *= 0.7;
    confidence = (1.0 - doubt) * (0.5 + 0.5 * static_cast<double>(direct) / seen_marked);
  }
  if (missing > 0) {
    const double seconds = missing / (s.input.rate > 0 ? s.input.rate : 120.0);
    const double gap = (0.5 + 0.5 * static_cast<double>(supported) / missing) / (1.0 + seconds / 2.0);
    confidence = std::min(confidence, gap);
  }
  return confidence;
}

}  // namespace kinrepair
