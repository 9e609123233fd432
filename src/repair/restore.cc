// The last word on what changed: samples the options say must stay as they were are put back bit for
// bit (gaps only, markers kept out, intervals below min_confidence or rejected by a person), and the
// changed-sample mask of the result is made from the intervals that remain.
#include <algorithm>
#include <cstring>
#include <map>
#include <tuple>

#include <fmt/format.h>

#include "kinrepair/core/error.h"
#include "kinrepair/core/text.h"
#include "repair/repair_state.h"

namespace kinrepair {

const char* decision_name(IntervalDecision::Kind k) { return k == IntervalDecision::Kind::kReject ? "reject" : "accept"; }

const char* left_reason_name(LeftReason r) { return r == LeftReason::kRejected ? "rejected" : "low-confidence"; }

namespace {

// A decision's marker names take column c: the label as in the take, as the report JSON writes it
// (printable_utf8), or without its subject prefix.
bool names_column(const std::string& marker, const MarkerTake& take, int c) {
  const std::string& label = take.labels[static_cast<std::size_t>(c)];
  return label == marker || printable_utf8(label) == marker || strip_subject_prefix(label) == marker;
}

std::string describe(const IntervalDecision& d) {
  return fmt::format("\"{}\" {} frames {}-{}", d.marker, d.decision == IntervalDecision::Kind::kReject ? "rejected" : "accepted",
                     d.first, d.last);
}

// Why a decision matches nothing, with what the repair has for that marker.
[[noreturn]] void unmatched(const IntervalDecision& d, const MarkerTake& input, const RepairResult& result) {
  std::vector<int> columns;
  for (int c = 0; c < input.num_markers(); ++c)
    if (names_column(d.marker, input, c)) columns.push_back(c);
  std::string detail;
  if (columns.empty()) {
    detail = "the take has no marker of that label";
  } else {
    auto of_marker = [&](const RepairInterval& iv) { return std::find(columns.begin(), columns.end(), iv.marker) != columns.end(); };
    for (const auto& g : result.left_gaps)
      if (of_marker(g) && g.first == d.first && g.last == d.last)
        detail = "that is a gap longer than the max-gap limit, left missing and not repaired";
    if (detail.empty()) {
      std::vector<std::string> spans;
      for (const auto& iv : result.intervals)
        if (of_marker(iv)) spans.push_back(fmt::format("{}-{}", iv.first, iv.last));
      const std::size_t shown = std::min<std::size_t>(spans.size(), 8);
      detail = spans.empty() ? "the repair has no interval of that marker"
                             : fmt::format("the repair's intervals of that marker: {}{}",
                                           fmt::join(spans.begin(), spans.begin() + static_cast<std::ptrdiff_t>(shown), ", "),
                                           spans.size() > shown ? ", ..." : "");
    }
  }
  throw Error(fmt::format("repair: the decision {} matches no interval of this repair ({}); the decisions belong "
                          "to another take or to a repair with other settings",
                          describe(d), detail));
}

}  // namespace

void leave_reviewed_intervals(const MarkerTake& input, const RepairOptions& options, RepairResult& result) {
  if (options.min_confidence <= 0.0 && options.decisions.empty()) return;
  // Each interval's decision, if any; every decision must find its interval.
  std::vector<const IntervalDecision*> decided(result.intervals.size(), nullptr);
  for (const IntervalDecision& d : options.decisions) {
    bool found = false;
    for (std::size_t i = 0; i < result.intervals.size(); ++i) {
      const RepairInterval& iv = result.intervals[i];
      if (iv.first != d.first || iv.last != d.last || !names_column(d.marker, input, iv.marker)) continue;
      found = true;
      if (decided[i] != nullptr && decided[i]->decision != d.decision)
        throw Error(fmt::format("repair: the decisions {} and {} name the same interval", describe(*decided[i]), describe(d)));
      decided[i] = &d;
    }
    if (!found) unmatched(d, input, result);
  }
  std::vector<RepairInterval> kept;
  kept.reserve(result.intervals.size());
  for (std::size_t i = 0; i < result.intervals.size(); ++i) {
    const RepairInterval& iv = result.intervals[i];
    const bool low = iv.confidence < options.min_confidence;
    const bool rejected = decided[i] != nullptr && decided[i]->decision == IntervalDecision::Kind::kReject;
    const bool accepted = decided[i] != nullptr && decided[i]->decision == IntervalDecision::Kind::kAccept;
    if (rejected || (low && !accepted)) {
      result.left_intervals.push_back({iv, rejected ? LeftReason::kRejected : LeftReason::kLowConfidence});
    } else {
      if (low) ++result.accepted_below_confidence;
      kept.push_back(iv);
    }
  }
  // A relabelled swap is one change: its intervals exchanged samples between labels, so leaving one half
  // as it was while the other keeps the sample it took would show that sample under both labels. A kept
  // relabelled interval that holds, at a frame of a left relabelled interval, that interval's input
  // sample (bit for bit) is left too, for the same reason (a rejection wins over an acceptance of the
  // other half), until no more are found (swaps of three labels).
  auto same_bits = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::memcmp(a.data(), b.data(), 3 * sizeof(double)) == 0;
  };
  for (std::size_t li = 0; li < result.left_intervals.size(); ++li) {
    const LeftInterval left = result.left_intervals[li];
    const RepairInterval& a = left.interval;
    if (a.reason != IntervalReason::kRelabelled) continue;
    std::erase_if(kept, [&](const RepairInterval& b) {
      if (b.reason != IntervalReason::kRelabelled || b.marker == a.marker) return false;
      for (int f = std::max(a.first, b.first); f <= std::min(a.last, b.last); ++f)
        if (input.valid(f, a.marker) && result.repaired.valid(f, b.marker) &&
            same_bits(result.repaired.position(f, b.marker), input.position(f, a.marker))) {
          result.left_intervals.push_back({b, left.why});
          if (b.confidence < options.min_confidence) --result.accepted_below_confidence;  // it was counted kept
          return true;
        }
      return false;
    });
  }
  result.intervals = std::move(kept);
  // As they were, bit for bit: position and validity (a missing sample stays missing).
  for (const LeftInterval& left : result.left_intervals) {
    const RepairInterval& iv = left.interval;
    for (int f = iv.first; f <= iv.last; ++f) {
      result.repaired.position(f, iv.marker) = input.position(f, iv.marker);
      result.repaired.set_valid(f, iv.marker, input.valid(f, iv.marker));
    }
  }
}

void restore_kept_samples(const RepairState& s, RepairResult& result) {
  const MarkerTake& take = s.input;
  const int n = s.frames;
  if (s.options.gaps_only)  // what was seen stays bit for bit (the fills only wrote missing samples)
    for (int f = 0; f < n; ++f)
      for (int c = 0; c < take.num_markers(); ++c)
        if (take.valid(f, c)) result.repaired.set(f, c, take.position(f, c));
  // Markers kept out of the repair: as they were, bit for bit (a relabelled swap may have moved a
  // sample into one; the relabelled intervals of such markers go too).
  for (int c = 0; c < take.num_markers(); ++c) {
    if (s.may_change[static_cast<std::size_t>(c)]) continue;
    ++result.kept_markers;
    for (int f = 0; f < n; ++f) {
      result.repaired.position(f, c) = take.position(f, c);
      result.repaired.set_valid(f, c, take.valid(f, c));
    }
  }
  if (result.kept_markers > 0)
    std::erase_if(result.intervals, [&](const RepairInterval& iv) { return !s.may_change[static_cast<std::size_t>(iv.marker)]; });
  // The evidence rule: a seen sample inside an interval that was not marked itself (a few good frames
  // between two runs, which the interval merged into one fill) is written back as it was; the fill
  // around it still runs as one blend, which measured better on long gaps than two fills meeting there.
  const auto m = static_cast<std::size_t>(take.num_markers());
  std::vector<std::uint8_t> kept_inside;
  if (s.options.evidence.enabled && !s.options.gaps_only) {
    kept_inside.assign(static_cast<std::size_t>(n) * m, 0);
    const FrameGrid<std::uint8_t>& given_back = s.relabelled.given_back;
    for (const auto& iv : result.intervals) {
      const int k = s.layout_of_column[static_cast<std::size_t>(iv.marker)];
      if (k < 0 || iv.reason == IntervalReason::kRelabelled) continue;
      for (int f = iv.first; f <= iv.last; ++f) {
        if (!take.valid(f, iv.marker) || s.marks.bad(f, k) || (!given_back.empty() && given_back(f, k))) continue;
        result.repaired.position(f, iv.marker) = take.position(f, iv.marker);
        result.repaired.set_valid(f, iv.marker, true);
        kept_inside[static_cast<std::size_t>(f) * m + iv.marker] = 1;
      }
    }
  }
  // The review: intervals below min_confidence and those a person rejected, as they were.
  leave_reviewed_intervals(take, s.options, result);
  result.changed.assign(static_cast<std::size_t>(n) * m, 0);
  for (const auto& iv : result.intervals)
    for (int f = iv.first; f <= iv.last; ++f) {
      const std::size_t i = static_cast<std::size_t>(f) * m + iv.marker;
      result.changed[i] = kept_inside.empty() || !kept_inside[i];
    }
  // A kept interval overlapping a left one (a relabelled sample in a fill's merge gap) lost those samples.
  for (const auto& left : result.left_intervals)
    for (int f = left.interval.first; f <= left.interval.last; ++f)
      result.changed[static_cast<std::size_t>(f) * m + left.interval.marker] = 0;
}

}  // namespace kinrepair
