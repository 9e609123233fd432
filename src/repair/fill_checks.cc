// The checks after a kinematic fill: the donor check (a rigid body of neighbours in view places the
// marker) and the limb check (a limb out of view: the reference's bridge against the marker-level
// fills, validated beside the interval). IntervalFillOptions::donor_check_m, limb_check_factor.
#include <algorithm>
#include <cmath>
#include <limits>

#include "kinrepair/fill/fill.h"
#include "repair/reference_steps.h"
#include "kinrepair/subject/skinning.h"
#include "repair/fill_steps.h"

namespace kinrepair {
namespace {

// Donor check (IntervalFillOptions::donor_check_m, repair.h): the (at most three) neighbours whose
// distance to the marker stays most nearly constant around an interval, steadiest first.
std::vector<int> near_rigid_donors(const MarkerTake& unmarked, int column, int first, int last,
                                              const std::vector<int>& candidates, const IntervalFillOptions& o) {
  const int n = unmarked.num_frames();
  std::vector<std::pair<double, int>> found;  // (spread, column)
  for (int c : candidates) {
    if (c == column) continue;
    bool throughout = true;
    for (int f = first - 1; f <= last + 1 && throughout; ++f) throughout = unmarked.valid(f, c);
    if (!throughout) continue;
    double sum = 0, sum2 = 0;
    int count = 0;
    auto add = [&](int f) {
      if (!unmarked.valid(f, c) || !unmarked.valid(f, column)) return;
      const double d = (unmarked.position(f, c) - unmarked.position(f, column)).norm();
      sum += d, sum2 += d * d, ++count;
    };
    for (int f = std::max(0, first - o.donor_window_frames); f < first; ++f) add(f);
    for (int f = last + 1; f <= std::min(n - 1, last + o.donor_window_frames); ++f) add(f);
    if (count < 10) continue;  // too little seen together to call it rigid
    const double mean = sum / count;
    const double spread = std::sqrt(std::max(0.0, sum2 / count - mean * mean));
    if (spread >= o.donor_rigidity_m) continue;
    found.push_back({spread, c});
  }
  std::sort(found.begin(), found.end());  // spread, then column on ties
  std::vector<int> out;
  for (std::size_t i = 0; i < found.size() && i < 3; ++i) out.push_back(found[i].second);
  return out;
}

// The largest change of a distance between two of the donors over frames [first, last] (all valid there).
double donor_spread(const MarkerTake& take, const std::vector<int>& donors, int first, int last) {
  double spread = 0;
  for (std::size_t p = 0; p < donors.size(); ++p)
    for (std::size_t q = p + 1; q < donors.size(); ++q) {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (int f = first; f <= last; ++f) {
        const double d = (take.position(f, donors[p]) - take.position(f, donors[q])).norm();
        lo = std::min(lo, d), hi = std::max(hi, d);
      }
      spread = std::max(spread, hi - lo);
    }
  return spread;
}

// Column c of `to` set to `from`'s: positions where valid there, invalid elsewhere.
void copy_column(const MarkerTake& from, MarkerTake& to, int c) {
  for (int f = 0; f < from.num_frames(); ++f) {
    if (from.valid(f, c))
      to.set(f, c, from.position(f, c));
    else
      to.set_valid(f, c, false);
  }
}

// A check's fill of the interval written into `out`, and named in the interval.
void put_fill(const SpanFill& fill, FillMethod method, RepairInterval& iv, MarkerTake& out) {
  for (int f = iv.first; f <= iv.last; ++f) out.set(f, iv.marker, fill.positions[static_cast<std::size_t>(f - iv.first)]);
  iv.fill = fill_method_name(method);
}

}  // namespace

bool check_fill_against_donors(const MarkerTake& unmarked, const std::vector<int>& candidates, RepairInterval& iv,
                               const IntervalFillOptions& options, MarkerTake& out, const std::vector<int>* joint_of_column) {
  const int n = unmarked.num_frames();
  const int c = iv.marker;
  if (iv.first < 1 || iv.last > n - 2 || !unmarked.valid(iv.first - 1, c) || !unmarked.valid(iv.last + 1, c)) return false;
  if (unmarked.rate > 0 && iv.last - iv.first + 1 > options.donor_check_max_s * unmarked.rate) return false;
  // Three or more near-rigid neighbours: the rigid body they form places the marker. A fill that strays
  // from it by more than the bar and by more than three times the rigid fill's own error on the spans
  // beside the interval (cross-validation where the marker and they were seen) followed the
  // reference's error. With one or two neighbours nothing is checked: the pattern fill from the
  // steadiest one, which this check used to try there, measured worse on the suite (docs/notes/repair-experiments.md).
  const std::vector<int> donors = near_rigid_donors(unmarked, c, iv.first, iv.last, candidates, options);
  if (donors.size() < 3) return false;
  // The neighbours are in view through the interval: if they do not stay a rigid body there themselves
  // (a knee's neighbours on thigh and shin while the knee bends), the rigid fill from them is no check.
  if (options.donor_check_max_spread_m > 0 && donor_spread(unmarked, donors, iv.first, iv.last) > options.donor_check_max_spread_m)
    return false;
  FillOptions fo;
  fo.donor_window_frames = options.donor_window_frames;
  fo.donors = donors;
  const SpanFill rigid = fill_span(unmarked, c, iv.first, iv.last, FillMethod::kRigid, fo);
  if (!rigid.filled) return false;
  double deviation = 0;
  for (int f = iv.first; f <= iv.last; ++f) deviation += (out.position(f, c) - rigid.positions[f - iv.first]).norm();
  deviation /= iv.last - iv.first + 1;
  if (deviation <= options.donor_check_m) return false;
  // Neighbours on the marker's own bone are rigid with it whatever the limb does; others may only have
  // kept still with it around the interval (donor_check_max_deviation_m).
  bool same_bone = joint_of_column != nullptr;
  for (int d : donors) same_bone = same_bone && (*joint_of_column)[d] == (*joint_of_column)[c];
  if (iv.reason == IntervalReason::kMissing && options.donor_check_max_deviation_m > 0 && !same_bone &&
      deviation > options.donor_check_max_deviation_m)
    return false;
  // Where no span as long as the interval fits beside it (a short take, other gaps nearby), shorter
  // ones: the rigid fill's error hardly grows with the span, unlike an interpolation's.
  double error = fill_validation_error(unmarked, c, iv.first, iv.last, FillMethod::kRigid, fo);
  double farthest = 0;  // of the neighbours from the marker, at the frame before the interval
  for (int d : donors) farthest = std::max(farthest, (unmarked.position(iv.first - 1, d) - unmarked.position(iv.first - 1, c)).norm());
  const bool short_spans = options.donor_check_min_validation_frames > 0 &&
                           (options.donor_check_short_span_max_distance_m <= 0 ||
                            farthest <= options.donor_check_short_span_max_distance_m);
  for (int len = (iv.last - iv.first + 1) / 2; error < 0 && short_spans && len >= options.donor_check_min_validation_frames;
       len /= 2) {
    // Spans as long as the first / last len frames of the interval: the one before it / after it.
    const double before = fill_validation_error(unmarked, c, iv.first, iv.first + len - 1, FillMethod::kRigid, fo);
    const double after = fill_validation_error(unmarked, c, iv.last - len + 1, iv.last, FillMethod::kRigid, fo);
    error = before >= 0 && after >= 0 ? 0.5 * (before + after) : std::max(before, after);
  }
  if (error < 0 || 3 * error >= deviation) return false;
  put_fill(rigid, FillMethod::kRigid, iv, out);
  return true;
}

std::vector<ObservedSpeed> observed_speeds(const MarkerTake& take) {
  const int n = take.num_frames(), m = take.num_markers();
  std::vector<ObservedSpeed> out(static_cast<std::size_t>(m));
  if (!(take.rate > 0)) return out;
  for (int f = 1; f < n; ++f)
    for (int c = 0; c < m; ++c)
      if (take.valid(f, c) && take.valid(f - 1, c)) {
        ObservedSpeed& o = out[static_cast<std::size_t>(c)];
        o.fastest = std::max(o.fastest, (take.position(f, c) - take.position(f - 1, c)).norm() * take.rate);
        ++o.pairs;
      }
  return out;
}

double fill_speed(const MarkerTake& take, int c, int first, int last, const std::vector<Eigen::Vector3d>& fill) {
  double fastest = 0;
  auto at = [&](int f, Eigen::Vector3d& p) {
    if (f >= first && f <= last) {
      p = fill[static_cast<std::size_t>(f - first)];
      return true;
    }
    if (f < 0 || f >= take.num_frames() || !take.valid(f, c)) return false;
    p = take.position(f, c);
    return true;
  };
  Eigen::Vector3d a, b;
  for (int f = first - 1; f < last + 1; ++f)
    if (at(f, a) && at(f + 1, b)) fastest = std::max(fastest, (b - a).norm() * take.rate);
  return fastest;
}

// Limb check (IntervalFillOptions::limb_check): an interval of a marker whose whole limb was out of view
// (no marker of its joints or below them seen throughout) has a reference that only bridged the limb's
// two observed poses (interpolate_unobserved_joints). That bridge, the pattern / rigid / local fills from
// the markers still in view, the marker's own spline and the PCA fill are tried on equally long spans before
// and after (the nearest where the marker was seen, up to limb_check_search lengths out), with the same
// markers hidden (where no such span fits, shorter ones for the fills from neighbours:
// limb_check_min_validation_frames); the best fill replaces the kinematic one when it validates clearly
// better there (PCA: limb_check_pca_factor). Returns true when it did.
// The limb check's PCA candidate decomposes the frames within this many interval lengths plus frames of
// it (as the robust reference's hidden-marker fills do, RobustSolveOptions::hidden_fill_pca_window_*).
constexpr int kPcaWindowLengths = 4;
constexpr int kPcaWindowFrames = 120;

bool check_unobserved_limb(const LimbCheckInputs& in, int k, RepairInterval& iv, const IntervalFillOptions& options,
                           MarkerTake& out, BridgeValidation* bridge) {
  const Subject& subject = in.subject;
  const JointTrajectory& reference = in.reference;
  const MarkerTake& unmarked = in.unmarked;
  const std::vector<int>& take_column = in.take_column;
  const std::vector<int>& root_markers = in.root_markers;
  const int root_min_markers = in.root_min_markers;
  const int n = unmarked.num_frames();
  const int m = subject.layout.num_markers();
  const int nj = subject.skeleton.num_joints();
  const int c = iv.marker;
  const int length = iv.last - iv.first + 1;
  if (iv.first < 1 || iv.last > n - 2 || !unmarked.valid(iv.first - 1, c) || !unmarked.valid(iv.last + 1, c)) return false;
  if (unmarked.rate > 0 && length > options.limb_check_max_s * unmarked.rate) return false;
  // Which markers were out of view at each frame of the interval (that pattern is replayed on the spans
  // beside it), and in how many frames no marker on marker k's joints or below them was in view.
  std::vector<std::uint8_t> hidden(static_cast<std::size_t>(length) * m, 1), never_hidden(static_cast<std::size_t>(m), 1);
  // And in how many frames fewer than root_min_markers of the root's own markers (root_markers, layout
  // indices) were in view.
  int unseen_frames = 0, root_hidden_frames = 0;
  std::vector<std::uint8_t> seen(static_cast<std::size_t>(nj));
  for (int i = 0; i < length; ++i) {
    std::fill(seen.begin(), seen.end(), 0);
    for (int q = 0; q < m; ++q) {
      const int col = take_column[q];
      const bool in_view = col >= 0 && unmarked.valid(iv.first + i, col);
      hidden[static_cast<std::size_t>(i) * m + q] = !in_view;
      if (!in_view) never_hidden[q] = 0;
      if (in_view && q != k)
        for (const auto& a : subject.layout.markers[q].attachments) seen[a.joint] = 1;
    }
    for (int j = nj - 1; j > 0; --j)
      if (seen[j]) seen[subject.skeleton.joint(j).parent] = 1;
    bool any = false;
    for (const auto& a : subject.layout.markers[k].attachments) any = any || seen[a.joint];
    unseen_frames += !any;
    int root_seen = 0;
    for (int q : root_markers) root_seen += !hidden[static_cast<std::size_t>(i) * m + q];
    root_hidden_frames += root_seen < root_min_markers;
  }
  // The reference saw the limb most of the time: the bridge does not model it (the donor check's
  // business), unless the interval is short, where the marker's own spline or a donor fill often beats a
  // reference that sits a few cm off the path (limb_check_any_view_max_s).
  const bool short_interval = unmarked.rate > 0 && length <= options.limb_check_any_view_max_s * unmarked.rate;
  if (2 * unseen_frames < length && !short_interval) return false;
  FillOptions fo;
  fo.donor_window_frames = options.donor_window_frames;
  for (int q = 0; q < m; ++q)
    if (never_hidden[q] && take_column[q] >= 0 && take_column[q] != c) fo.donors.push_back(take_column[q]);
  if (fo.donors.empty()) return false;

  // Candidates: the donor fills from the markers in view, and the marker's own spline through the
  // interval (with the whole chain above a limb out of view, e.g. a lower body hidden for half a second,
  // the bridge hangs the limb from a guessed pelvis; the marker's own smooth path is often closer), and
  // the local fill from its neighbours' frame (a forearm marker from the other wrist marker, the hand
  // and the elbow, as the rest of the take placed it).
  constexpr int kCandidates = 4;
  const FillMethod methods[kCandidates] = {FillMethod::kPattern, FillMethod::kRigid, FillMethod::kSpline, FillMethod::kLocal};
  // Interpolations (the pattern fill, the spline) err less on a shorter span than on the interval; the
  // fills from the marker's neighbours hardly do: only they are tried on the shorter spans.
  const bool from_neighbours[kCandidates] = {false, true, false, true};
  double err_bridge = 0, err_fill[kCandidates] = {0, 0, 0, 0};
  int count = 0, fill_count[kCandidates] = {0, 0, 0, 0};
  std::vector<Eigen::Vector3d> skinned(static_cast<std::size_t>(m));
  // Spans as long as the interval; where none fits beside it (a short take, other gaps nearby), spans as
  // long as its first / last half, quarter, ... (limb_check_min_validation_frames), as the donor check.
  int span = length;
  for (;;) {
    for (int side = 0; side < 2; ++side) {
      // The interval's frames the span stands for: its first `span` frames before it, its last after it.
      const int from = side == 0 ? 0 : length - span;
      const int a = validation_span_start(unmarked, c, iv.first + from, iv.first + from + span - 1, side, options.limb_check_search);
      if (a < 0) continue;
      const int b = a + span - 1;
      // The bridge on [a, b]: the reference's poses from a - 1 to b + 1 with the hidden markers unused inside.
      JointTrajectory window(span + 2, nj);
      for (int f = a - 1; f <= b + 1; ++f) reference.get_frame(f, window.whole_frame(f - a + 1));
      std::vector<std::uint8_t> used(static_cast<std::size_t>(window.num_frames()) * m, 0);
      for (int f = a - 1; f <= b + 1; ++f)
        for (int q = 0; q < m; ++q) {
          const int col = take_column[q];
          const bool inside = f >= a && f <= b;
          used[static_cast<std::size_t>(f - a + 1) * m + q] =
              col >= 0 && unmarked.valid(f, col) && !(inside && hidden[static_cast<std::size_t>(f - a + from) * m + q]);
        }
      interpolate_unobserved_joints(subject, used, window);
      auto rebuilt_k = [&](int f) {
        skin_markers(subject, window.whole_frame(f - a + 1), skinned.data());
        return skinned[k];
      };
      const Eigen::Vector3d p0 = rebuilt_k(a - 1) - unmarked.position(a - 1, c);
      const Eigen::Vector3d p1 = rebuilt_k(b + 1) - unmarked.position(b + 1, c);
      for (int f = a; f <= b; ++f) {
        const Eigen::Vector3d est = rebuilt_k(f) - hermite(BlendKind::kCubic, f - a + 1, span + 1, p0, Eigen::Vector3d::Zero(),
                                                          p1, Eigen::Vector3d::Zero());
        err_bridge += (est - unmarked.position(f, c)).norm();
      }
      count += span;
      for (int t = 0; t < kCandidates; ++t) {
        if (span < length && !from_neighbours[t]) continue;
        const SpanFill trial = fill_span(unmarked, c, a, b, methods[t], fo);
        if (!trial.filled) continue;
        for (int f = a; f <= b; ++f) err_fill[t] += (trial.positions[f - a] - unmarked.position(f, c)).norm();
        fill_count[t] += span;
      }
    }
    if (count > 0 || options.limb_check_min_validation_frames <= 0 || span / 2 < options.limb_check_min_validation_frames) break;
    span /= 2;
  }
  if (count == 0) return false;
  // PCA from every marker in view, on the same spans (validation_span_start) with the occlusion replayed.
  FillOptions pca;
  pca.pca_span_window_frames = kPcaWindowLengths * length + kPcaWindowFrames;
  const double pca_error = options.limb_check_pca_factor > 0 && length <= options.limb_check_pca_max_s * unmarked.rate
                               ? fill_validation_error(unmarked, c, iv.first, iv.last, FillMethod::kPca, pca,
                                                       options.limb_check_search, true)
                               : -1.0;
  err_bridge /= count;
  // With the pelvis out of view too the reference guessed the root inside the interval, but it saw it
  // on the spans beside it: there the bridge validates better than it was made.
  if (2 * root_hidden_frames >= length) err_bridge *= options.limb_check_hidden_root_factor;
  if (bridge != nullptr) *bridge = {err_bridge, span};
  // A kinematic fill that moves its marker much faster than its bone ever moved where it was seen (an
  // arm whose swivel only the prior holds, turned over within a few frames) is not kept whatever its
  // bridge validated: the best candidate that moves plausibly replaces it. Where a later pass fills the
  // interval again, that candidate stands in for the re-solve (which then finds the arm where it was);
  // in the last pass it must also have validated within speed_check_max_error_factor of the bridge.
  // Only where the bone was seen moving for several times the interval's length: a limb seen for a
  // moment (a whole arm hidden for most of a short take) has not shown how fast it goes.
  double speed_bar = 0.0;
  if (in.observed_speed != nullptr && options.speed_check_factor > 0) {
    const ObservedSpeed& seen = (*in.observed_speed)[static_cast<std::size_t>(c)];
    if (seen.pairs >= options.speed_check_min_seen_lengths * length) speed_bar = options.speed_check_factor * seen.fastest;
  }
  if (speed_bar > 0) {
    std::vector<Eigen::Vector3d> kinematic(static_cast<std::size_t>(length));
    for (int f = iv.first; f <= iv.last; ++f) kinematic[static_cast<std::size_t>(f - iv.first)] = out.position(f, c);
    if (fill_speed(unmarked, c, iv.first, iv.last, kinematic) > speed_bar) {
      std::vector<std::pair<double, int>> ranked;  // (validation error, candidate; kCandidates: PCA)
      for (int t = 0; t < kCandidates; ++t)
        if (fill_count[t] == count) ranked.push_back({err_fill[t] / fill_count[t], t});
      if (pca_error >= 0) ranked.push_back({pca_error, kCandidates});
      std::sort(ranked.begin(), ranked.end());
      for (const auto& [e, t] : ranked) {
        // For good (no later pass): only a candidate that validated nearly as well as the bridge.
        if (!in.refilled_later && !(e <= options.speed_check_max_error_factor * err_bridge)) break;
        const bool is_pca = t == kCandidates;
        const SpanFill fill = fill_span(unmarked, c, iv.first, iv.last, is_pca ? FillMethod::kPca : methods[t], is_pca ? pca : fo);
        if (!fill.filled || fill_speed(unmarked, c, iv.first, iv.last, fill.positions) > speed_bar) continue;
        put_fill(fill, is_pca ? FillMethod::kPca : methods[t], iv, out);
        if (bridge != nullptr) *bridge = {};  // settled: the neighbours' check leaves it
        return true;
      }
    }
  }
  int best = -1;
  double best_error = options.limb_check_factor * err_bridge;
  for (int t = 0; t < kCandidates; ++t) {
    if (fill_count[t] != count) continue;  // validated on fewer spans than the bridge: not comparable
    const double e = err_fill[t] / fill_count[t];
    if (e < best_error) best_error = e, best = t;
  }
  if (pca_error >= 0 && pca_error < options.limb_check_pca_factor * best_error) {
    const SpanFill fill = fill_span(unmarked, c, iv.first, iv.last, FillMethod::kPca, pca);
    if (fill.filled) {
      put_fill(fill, FillMethod::kPca, iv, out);
      return true;
    }
  }
  if (best < 0) return false;
  const SpanFill fill = fill_span(unmarked, c, iv.first, iv.last, methods[best], fo);
  if (!fill.filled) return false;
  put_fill(fill, methods[best], iv, out);
  return true;
}

bool check_filled_neighbours(const MarkerTake& unmarked, const std::vector<int>& candidates, RepairInterval& iv,
                             const BridgeValidation& bridge, const IntervalFillOptions& options, MarkerTake& filled,
                             MarkerTake& out, const NeighbourBones* bones) {
  const int c = iv.marker;
  const int length = iv.last - iv.first + 1;
  if (bridge.error_m < 0 || bridge.span <= 0 || bridge.span > length) return false;
  // The marker's own column as seen (its other intervals out), its neighbours as filled.
  copy_column(unmarked, filled, c);
  FillOptions fo;
  fo.donor_window_frames = options.donor_window_frames;
  // Neighbours in view for most of the interval only: where they were filled too (a trunk whose markers
  // were all hidden together), the local fill would carry their fills' error, and on the spans beside the
  // interval their fills came from a reference that saw the marker itself, so it validates far too well.
  for (int q : candidates) {
    if (q == c) continue;
    int seen = 0;
    for (int f = iv.first; f <= iv.last; ++f) seen += unmarked.valid(f, q);
    if (seen < options.filled_neighbours_min_seen * length) continue;
    fo.donors.push_back(q);
    if (bones != nullptr) fo.local_donor_rank.push_back(bones->rank(c, q));
  }
  double error = 0;
  long count = 0;
  // The spans the bridge was validated on: its length, before and after (validation_span_start).
  const int span = bridge.span;
  for (int side = 0; side < 2; ++side) {
    const int from = side == 0 ? 0 : length - span;
    const int a = validation_span_start(filled, c, iv.first + from, iv.first + from + span - 1, side, options.limb_check_search);
    if (a < 0) continue;
    const SpanFill trial = fill_span(filled, c, a, a + span - 1, FillMethod::kLocal, fo);
    if (!trial.filled) {
      count = 0;
      break;
    }
    for (int f = a; f < a + span; ++f) error += (trial.positions[f - a] - filled.position(f, c)).norm();
    count += span;
  }
  bool replaced = false;
  if (count > 0 && error / count < options.filled_neighbours_factor * bridge.error_m) {
    const SpanFill fill = fill_span(filled, c, iv.first, iv.last, FillMethod::kLocal, fo);
    if (fill.filled) {
      put_fill(fill, FillMethod::kLocal, iv, out);
      replaced = true;
    }
  }
  // Given back as `out` holds the column now.
  copy_column(out, filled, c);
  return replaced;
}

}  // namespace kinrepair
