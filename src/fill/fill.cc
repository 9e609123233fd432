// fill_gaps: which gaps a method is asked to fill, the dispatch to the method, the report.
#include "kinrepair/fill/fill.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

#include "fill/fill_internal.h"
#include "kinrepair/core/error.h"

namespace kinrepair {
namespace {

constexpr std::array<FillMethod, 8> kMethods = {FillMethod::kLinear,  FillMethod::kSpline, FillMethod::kQuintic,
                                                FillMethod::kPattern, FillMethod::kRigid,  FillMethod::kPca,
                                                FillMethod::kPolynomial, FillMethod::kLocal};

void check_options(const MarkerTake& take, const FillOptions& o) {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw Error("fill: " + what);
  };
  require(o.max_gap_frames >= 0, "max_gap_frames must be >= 0 (0 = any length), got " + std::to_string(o.max_gap_frames));
  for (int d : o.donors)
    require(d >= 0 && d < take.num_markers(), "donor index " + std::to_string(d) + " is outside the take's " +
                                                  std::to_string(take.num_markers()) + " markers");
  require(o.donor_window_frames >= 1, "donor_window_frames must be >= 1");
  require(o.local_donor_rank.empty() || o.local_donor_rank.size() == o.donors.size(),
          "local_donor_rank must be empty or hold one rank per donor");
  require(o.rigid_auto_donors >= 3, "rigid_auto_donors must be >= 3");
  require(o.rigid_min_spread >= 0, "rigid_min_spread must be >= 0");
  require(o.spline_border_frames >= 1, "spline_border_frames must be >= 1");
  require(o.quintic_max_border_frames >= 1, "quintic_max_border_frames must be >= 1");
  require(o.polynomial_degree >= 0 && o.polynomial_degree <= 10, "polynomial_degree must be 0..10");
  require(o.polynomial_border_frames >= 1, "polynomial_border_frames must be >= 1");
  require(o.pca_weight_scale > 0, "pca_weight_scale must be > 0");
  require(o.pca_missing_weight > 0, "pca_missing_weight must be > 0");
  require(o.pca_distal_threshold > 0, "pca_distal_threshold must be > 0");
  require(o.pca_min_cumulative_sv > 0 && o.pca_min_cumulative_sv <= 1, "pca_min_cumulative_sv must be in (0, 1]");
  require(o.pca_min_complete_frames >= 1, "pca_min_complete_frames must be >= 1");
  require(o.pca_span_window_frames >= 0, "pca_span_window_frames must be >= 0 (0 = the whole take)");
  require(o.local_feature_markers >= 0, "local_feature_markers must be >= 0");
  require(o.local_ridge >= 0 && std::isfinite(o.local_ridge), "local_ridge must be finite and >= 0");
  require(o.local_window_frames >= 0, "local_window_frames must be >= 0 (0 = the whole take)");
}

// Frames [lo, hi] of a take (samples, validity and metadata), as a take of their own.
MarkerTake copy_frames(const MarkerTake& take, int lo, int hi) {
  const int m = take.num_markers();
  MarkerTake out(hi - lo + 1, m);
  out.labels = take.labels;
  out.rate = take.rate;
  const auto begin = static_cast<std::ptrdiff_t>(lo) * m, end = static_cast<std::ptrdiff_t>(hi + 1) * m;
  std::copy(take.positions().begin() + begin, take.positions().begin() + end, out.positions().begin());
  std::copy(take.valid_mask().begin() + begin, take.valid_mask().begin() + end, out.valid_mask().begin());
  return out;
}

// The frames [lo, hi] that fill_span(pca) decomposes for the span [first, last].
std::pair<int, int> pca_window(const MarkerTake& take, int first, int last, const FillOptions& o) {
  if (o.pca_span_window_frames <= 0) return {0, take.num_frames() - 1};
  return {std::max(0, first - o.pca_span_window_frames), std::min(take.num_frames() - 1, last + o.pca_span_window_frames)};
}

}  // namespace

std::string_view fill_method_name(FillMethod method) {
  switch (method) {
    case FillMethod::kLinear: return "linear";
    case FillMethod::kSpline: return "spline";
    case FillMethod::kQuintic: return "quintic";
    case FillMethod::kPattern: return "pattern";
    case FillMethod::kRigid: return "rigid";
    case FillMethod::kPca: return "pca";
    case FillMethod::kPolynomial: return "polynomial";
    case FillMethod::kLocal: return "local";
  }
  return "unknown";
}

FillMethod parse_fill_method(std::string_view name) {
  std::string valid;
  for (FillMethod m : kMethods) {
    if (fill_method_name(m) == name) return m;
    valid += (valid.empty() ? "" : ", ") + std::string(fill_method_name(m));
  }
  throw Error("unknown fill method \"" + std::string(name) + "\" (valid: " + valid + ")");
}

std::span<const FillMethod> all_fill_methods() { return kMethods; }

FillReport fill_gaps(MarkerTake& take, FillMethod method, const FillOptions& options) {
  check_options(take, options);
  const int n = take.num_frames();
  FillReport report;
  std::vector<fill_internal::GapJob> jobs;
  std::vector<std::size_t> job_gap;  // report.gaps index of each job
  for (int m = 0; m < take.num_markers(); ++m) {
    for (const Gap& g : find_gaps(take, m)) {
      FilledGap fg{m, g.first, g.last, false, {}};
      const bool at_start = g.first == 0, at_end = g.last == n - 1;
      if (at_start && at_end)
        fg.why_not = "marker never valid";
      else if ((at_start || at_end) && !options.fill_edges)
        fg.why_not = std::string("touches the ") + (at_start ? "first" : "last") + " frame (fill_edges is off)";
      else if (options.max_gap_frames > 0 && g.length() > options.max_gap_frames)
        fg.why_not = "longer than max_gap_frames (" + std::to_string(options.max_gap_frames) + ")";
      if (fg.why_not.empty()) {
        jobs.push_back({m, g.first, g.last, !at_start, !at_end});
        job_gap.push_back(report.gaps.size());
      }
      report.gaps.push_back(std::move(fg));
    }
  }

  // Every result is computed from the input before any is written back (fills never feed fills).
  std::vector<fill_internal::GapResult> results;
  if (method == FillMethod::kPca) {
    results = fill_internal::fill_pca(take, jobs, options);
  } else {
    results.reserve(jobs.size());
    for (const auto& job : jobs) {
      if (method == FillMethod::kPattern)
        results.push_back(fill_internal::fill_pattern(take, job, options));
      else if (method == FillMethod::kRigid)
        results.push_back(fill_internal::fill_rigid(take, job, options));
      else if (method == FillMethod::kLocal)
        results.push_back(fill_internal::fill_local(take, job, options));
      else
        results.push_back(fill_internal::fill_interpolating(take, job, method, options));
    }
  }
  for (std::size_t k = 0; k < jobs.size(); ++k) {
    FilledGap& fg = report.gaps[job_gap[k]];
    fg.filled = results[k].filled;
    fg.why_not = results[k].why_not;
    if (!fg.filled) continue;
    for (int f = fg.first; f <= fg.last; ++f) take.set(f, fg.marker, results[k].positions[f - fg.first]);
  }
  for (const FilledGap& fg : report.gaps) (fg.filled ? report.filled_samples : report.unfilled_samples) += fg.length();
  return report;
}

SpanFill fill_span(const MarkerTake& take, int marker, int first, int last, FillMethod method,
                   const FillOptions& options) {
  check_options(take, options);
  const int n = take.num_frames();
  if (marker < 0 || marker >= take.num_markers() || first < 0 || last >= n || first > last)
    throw Error("fill_span: marker " + std::to_string(marker) + " frames " + std::to_string(first) + "-" +
                std::to_string(last) + " outside the take (" + std::to_string(n) + " frames x " +
                std::to_string(take.num_markers()) + " markers)");
  SpanFill out;
  const bool has_before = first > 0, has_after = last < n - 1;
  if ((has_before && !take.valid(first - 1, marker)) || (has_after && !take.valid(last + 1, marker))) {
    out.why_not = "a border frame of the span is not valid";
    return out;
  }
  if (!has_before && !has_after) {
    out.why_not = "marker never valid";
    return out;
  }
  if ((!has_before || !has_after) && !options.fill_edges) {
    out.why_not = std::string("touches the ") + (has_before ? "last" : "first") + " frame (fill_edges is off)";
    return out;
  }
  const fill_internal::GapJob job{marker, first, last, has_before, has_after};
  if (method == FillMethod::kPca) {
    // fill_pca reads the marker's validity: a copy of the window with the span hidden.
    const auto [lo, hi] = pca_window(take, first, last, options);
    MarkerTake window = copy_frames(take, lo, hi);
    for (int f = first; f <= last; ++f) window.set_valid(f - lo, marker, false);
    const fill_internal::GapJob shifted{marker, first - lo, last - lo, has_before, has_after};
    fill_internal::GapResult r = std::move(fill_internal::fill_pca(window, {shifted}, options).front());
    out.filled = r.filled;
    out.why_not = std::move(r.why_not);
    out.positions = std::move(r.positions);
    return out;
  }
  fill_internal::GapResult r = method == FillMethod::kPattern ? fill_internal::fill_pattern(take, job, options)
                               : method == FillMethod::kRigid ? fill_internal::fill_rigid(take, job, options)
                               : method == FillMethod::kLocal ? fill_internal::fill_local(take, job, options)
                                                              : fill_internal::fill_interpolating(take, job, method, options);
  out.filled = r.filled;
  out.why_not = std::move(r.why_not);
  out.positions = std::move(r.positions);
  return out;
}

int validation_span_start(const MarkerTake& take, int marker, int first, int last, int side, int search_lengths) {
  const int n = take.num_frames();
  const int length = last - first + 1;
  if (length <= 0 || marker < 0 || marker >= take.num_markers()) return -1;
  for (int shift = 0; shift <= std::max(0, search_lengths) * length; ++shift) {
    const int a = side == 0 ? first - 1 - length - shift : last + 2 + shift;
    if (a < 1 || a + length - 1 > n - 2) return -1;
    bool seen = true;
    for (int f = a - 1; f <= a + length && seen; ++f) seen = take.valid(f, marker);
    if (seen) return a;
  }
  return -1;
}

double fill_validation_error(const MarkerTake& take, int marker, int first, int last, FillMethod method,
                             const FillOptions& options, int search_lengths, bool replay_occlusion) {
  const int length = last - first + 1;
  double sum = 0;
  long count = 0;
  for (int side = 0; side < 2; ++side) {
    const int a = validation_span_start(take, marker, first, last, side, search_lengths);
    if (a < 0) continue;
    SpanFill trial;
    if (!replay_occlusion) {
      trial = fill_span(take, marker, a, a + length - 1, method, options);
    } else {
      // A copy with the occlusion of [first, last] replayed on the span: only pca's window when it has
      // one, else the whole take (the other methods read a few frames around the span, but which ones
      // depends on the method and on where the marker was seen).
      const auto [lo, hi] = method == FillMethod::kPca ? pca_window(take, a, a + length - 1, options)
                                                       : std::pair<int, int>{0, take.num_frames() - 1};
      MarkerTake replayed = copy_frames(take, lo, hi);
      for (int i = 0; i < length; ++i)
        for (int q = 0; q < take.num_markers(); ++q)
          if (q != marker && !take.valid(first + i, q)) replayed.set_valid(a + i - lo, q, false);
      trial = fill_span(replayed, marker, a - lo, a - lo + length - 1, method, options);
    }
    if (!trial.filled) continue;
    for (int f = a; f < a + length; ++f) sum += (trial.positions[f - a] - take.position(f, marker)).norm();
    count += length;
  }
  return count > 0 ? sum / count : -1.0;
}

}  // namespace kinrepair
