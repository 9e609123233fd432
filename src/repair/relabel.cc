// Label swaps: samples that are another label's given back to it before anything is filled, by the
// markers' own paths (find_path_swaps) and per frame by the reference; the reference solved again
// where a given-back span still disagrees with it; the given-back samples as intervals of their own.
#include <algorithm>

#include "kinrepair/core/label_swaps.h"
#include "repair/repair_state.h"

namespace kinrepair {
namespace {

// Spans where two labels traded places by their paths and the model found one of them far: both
// samples are given back over the whole span (the per-frame test sees only the far one). Returns the
// samples moved.
long give_back_path_swaps(RepairState& s) {
  const DetectOptions& d = s.options.detect;
  const MarkerTake& take = s.input;
  Relabelling& r = s.relabelled;
  long moved = 0;
  for (const PathSwap& sw : find_path_swaps(take, s.match.take_column, take.rate, d.path_swap)) {
    const int ka = s.layout_of_column[sw.a], kb = s.layout_of_column[sw.b];
    int far_frames = 0;
    for (int f = sw.first; f <= sw.last; ++f)
      far_frames += s.marks.is(f, ka, IntervalReason::kFarFromReference) || s.marks.is(f, kb, IntervalReason::kFarFromReference);
    if (far_frames < d.path_swap_min_far_fraction * (sw.last - sw.first + 1)) continue;
    for (int f = sw.first; f <= sw.last; ++f) {
      const bool seen_a = take.valid(f, sw.a), seen_b = take.valid(f, sw.b);
      if (seen_b) r.take.set(f, sw.a, take.position(f, sw.b));
      else r.take.set_valid(f, sw.a, false);
      if (seen_a) r.take.set(f, sw.b, take.position(f, sw.a));
      else r.take.set_valid(f, sw.b, false);
      r.given_back(f, ka) = seen_b;
      r.given_back(f, kb) = seen_a;
      r.path_span(f, ka) = r.path_span(f, kb) = 1;
      moved += seen_a + seen_b;
    }
  }
  return moved;
}

// Per frame: an observed sample found far from its own rebuilt marker but close to the rebuilt position
// of another marker that is itself marked (missing or far) is that marker's sample; given back nearest
// pairs first. Returns the samples moved.
long give_back_frame_swaps(RepairState& s) {
  const MarkerTake& take = s.input;
  const Marks& marks = s.marks;
  Relabelling& r = s.relabelled;
  const int m = s.markers;
  struct Candidate {
    double distance;
    int from, to;
  };
  std::vector<Candidate> candidates;
  std::vector<std::uint8_t> used_from(static_cast<std::size_t>(m)), used_to(static_cast<std::size_t>(m));
  long moved = 0;
  for (int f = 0; f < s.frames; ++f) {
    candidates.clear();
    for (int a = 0; a < m; ++a) {
      if (!marks.is(f, a, IntervalReason::kFarFromReference) || r.path_span(f, a)) continue;
      const Eigen::Vector3d& o = take.position(f, s.match.take_column[a]);
      const double own = (o - s.rebuilt(f, a)).norm();
      for (int b = 0; b < m; ++b) {
        if (b == a || s.match.take_column[b] < 0 || r.path_span(f, b) ||
            !(marks.is(f, b, IntervalReason::kFarFromReference) || marks.is(f, b, IntervalReason::kMissing)))
          continue;
        const double dist = (o - s.rebuilt(f, b)).norm();
        if (dist < marks.distance_bar[b] && dist < 0.5 * own) candidates.push_back({dist, a, b});
      }
    }
    if (candidates.empty()) continue;
    std::sort(candidates.begin(), candidates.end(), [](const Candidate& p, const Candidate& q) {
      return p.distance != q.distance ? p.distance < q.distance : (p.from != q.from ? p.from < q.from : p.to < q.to);
    });
    std::fill(used_from.begin(), used_from.end(), 0);
    std::fill(used_to.begin(), used_to.end(), 0);
    for (const Candidate& c : candidates) {
      if (used_from[c.from] || used_to[c.to]) continue;
      used_from[c.from] = used_to[c.to] = 1;
      r.take.set(f, s.match.take_column[c.to], take.position(f, s.match.take_column[c.from]));
      r.given_back(f, c.to) = 1;
      ++moved;
    }
    for (int a = 0; a < m; ++a)  // gave its sample away and got none back: now missing
      if (used_from[a] && !used_to[a]) r.take.set_valid(f, s.match.take_column[a], false);
  }
  return moved;
}

}  // namespace

void relabel_swaps(RepairState& s) {
  if (!s.options.detect.relabel_swaps || s.options.gaps_only) return;
  Relabelling& r = s.relabelled;
  r.take.clear();
  r.given_back.assign(s.frames, s.markers, 0);
  r.path_span.assign(s.frames, s.markers, 0);
  if (s.options.detect.path_swap_min_far_fraction <= 1.0) r.path_samples = give_back_path_swaps(s);
  r.samples = r.path_samples + give_back_frame_swaps(s);
  if (r.samples == 0) {
    r.take.clear();  // X stays the input
    return;
  }
  detect(s);
}

// The spans the path test gave back: the reference was solved with the swap there, and its distance
// test would keep the swapped marker out for good. It is solved again on the frames where a given-back
// sample is still found far (with a margin of the smoothing window), each from its own pose, from the
// relabelled take without the samples still found bad outside the spans; everywhere else it stays as
// it was (a re-solve of the whole take, or of whole spans, loses what the reference did for gaps:
// measured in docs/notes/repair-experiments.md).
void resolve_swapped_spans(RepairState& s) {
  const Relabelling& r = s.relabelled;
  if (r.path_samples == 0 || !s.ref.has_channels() || !s.reference.can_resolve()) return;
  const int n = s.frames, m = s.markers, j = s.joints;
  const Skeleton& skeleton = s.subject.skeleton;
  const RelabelledTake& x = s.take();
  const int margin = std::max(3, s.reference.traits().smoothing_window);
  std::vector<std::uint8_t> in_span(static_cast<std::size_t>(n), 0);
  for (int f = 0; f < n; ++f) {
    bool far_in_span = false;  // a frame the old reference fails
    for (int k = 0; k < m && !far_in_span; ++k)
      far_in_span = r.path_span(f, k) && s.marks.is(f, k, IntervalReason::kFarFromReference);
    if (far_in_span)
      for (int g = std::max(0, f - margin); g <= std::min(n - 1, f + margin); ++g) in_span[g] = 1;
  }
  // Only the joints the swapped markers hang on, and those below them, take the new solve: the rest of
  // the body keeps the reference's own handling of its gaps (priors, hidden fills, bridges).
  std::vector<std::uint8_t> resolved_joint(static_cast<std::size_t>(j), 0);
  for (int k = 0; k < m; ++k) {
    bool swapped = false;
    for (int f = 0; f < n && !swapped; ++f) swapped = r.path_span(f, k);
    if (swapped)
      for (const auto& att : s.subject.layout.markers[k].attachments) resolved_joint[att.joint] = 1;
  }
  for (int i = 1; i < j; ++i)
    if (resolved_joint[skeleton.joint(i).parent]) resolved_joint[i] = 1;
  const int nc = skeleton.num_channels();
  const RunContext run{s.options.run.num_threads, {}};
  for (int a = 0; a < n;) {
    if (!in_span[a]) {
      ++a;
      continue;
    }
    int b = a;
    while (b + 1 < n && in_span[b + 1]) ++b;
    const int len = b - a + 1;
    MarkerTake window(len, x.num_markers());
    window.labels = x.labels();
    window.rate = x.rate();
    Motion start(len, nc, s.ref.channels.frame_time);
    for (int f = a; f <= b; ++f) {
      std::copy(s.ref.channels.frame(f), s.ref.channels.frame(f) + nc, start.frame(f - a));
      for (int c = 0; c < x.num_markers(); ++c)
        if (x.valid(f, c)) window.set(f - a, c, x.position(f, c));
      for (int k = 0; k < m; ++k)
        if (s.marks.bad(f, k) && !s.marks.is(f, k, IntervalReason::kJointDisagreement) && !r.path_span(f, k))
          window.set_valid(f - a, s.match.take_column[k], false);
    }
    const ReferenceSolve again = s.reference.resolve(s.subject, window, std::move(start), 0.0, run);
    for (int f = a; f <= b; ++f)
      for (int i = 0; i < j; ++i) {
        if (!resolved_joint[i]) continue;
        s.ref.globals.copy_from(f, i, again.globals, f - a);
        const int c0 = skeleton.joint(i).first_channel;
        std::copy(again.channels.frame(f - a) + c0, again.channels.frame(f - a) + c0 + skeleton.joint(i).num_channels(),
                  s.ref.channels.frame(f) + c0);
      }
    a = b + 1;
  }
  detect(s);
}

void add_relabelled_intervals(const RepairState& s, RepairResult& result) {
  const FrameGrid<std::uint8_t>& given_back = s.relabelled.given_back;
  if (given_back.empty()) return;
  auto left = [&](int f, int k) { return given_back(f, k) && !s.marks.bad(f, k); };  // no fill overwrote it
  for (int k = 0; k < s.markers; ++k) {
    const int c = s.match.take_column[k];
    if (c < 0) continue;
    for (int f = 0; f < s.frames;) {
      if (!left(f, k)) {
        ++f;
        continue;
      }
      int e = f;
      while (e + 1 < s.frames && left(e + 1, k)) ++e;
      RepairInterval iv;
      iv.marker = c;
      iv.first = f;
      iv.last = e;
      iv.reason = IntervalReason::kRelabelled;
      iv.fill = "relabelled";
      // The sample was another label's: its own evidence (a swap), by the paths or the model.
      iv.evidence = kEvidenceSwap;
      iv.confidence = 0.9;
      for (int g = f; g <= e; ++g) iv.frames_missing += !s.input.valid(g, c);
      // The other labels whose input samples these are (bit for bit: a sample given back is moved, not
      // recomputed).
      std::vector<std::uint8_t> partner(static_cast<std::size_t>(s.input.num_markers()), 0);
      for (int g = f; g <= e; ++g) {
        if (!result.repaired.valid(g, c)) continue;
        const Eigen::Vector3d& p = result.repaired.position(g, c);
        for (int q = 0; q < s.input.num_markers(); ++q)
          if (q != c && s.input.valid(g, q) && s.input.position(g, q) == p) partner[static_cast<std::size_t>(q)] = 1;
      }
      for (int q = 0; q < s.input.num_markers(); ++q)
        if (partner[static_cast<std::size_t>(q)]) iv.partners.push_back(q);
      result.intervals.push_back(iv);
      f = e + 1;
    }
  }
  std::sort(result.intervals.begin(), result.intervals.end(), [](const RepairInterval& a, const RepairInterval& b) {
    return a.marker != b.marker ? a.marker < b.marker : a.first < b.first;
  });
}

}  // namespace kinrepair
