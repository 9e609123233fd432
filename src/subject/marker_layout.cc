#include "kinrepair/subject/marker_layout.h"

#include <cmath>
#include <unordered_set>

#include <fmt/format.h>

#include "kinrepair/core/error.h"
#include "kinrepair/core/marker_take.h"

namespace kinrepair {
namespace {

// "A, B, C" of some labels, at most `limit` of them then "... (N more)".
template <typename LabelOf>
std::string list_labels(const std::vector<int>& items, LabelOf label_of, std::size_t limit = 20) {
  std::string out;
  for (std::size_t i = 0; i < items.size() && i < limit; ++i) {
    if (i) out += ", ";
    out += label_of(items[i]);
  }
  if (items.size() > limit) out += fmt::format(", ... ({} more)", items.size() - limit);
  return out;
}

}  // namespace

int MarkerLayout::find(std::string_view label) const {
  const std::string_view bare = strip_subject_prefix(label);
  for (int m = 0; m < num_markers(); ++m)
    if (markers[static_cast<std::size_t>(m)].label == bare) return m;
  return -1;
}

std::vector<int> MarkerLayout::main_joints() const {
  std::vector<int> joint(markers.size(), -1);
  for (std::size_t k = 0; k < markers.size(); ++k) {
    double best = -1;
    for (const MarkerAttachment& a : markers[k].attachments)
      if (a.weight > best) best = a.weight, joint[k] = a.joint;
  }
  return joint;
}

void MarkerLayout::validate(const Skeleton& skeleton) const {
  std::unordered_set<std::string> seen;
  for (int m = 0; m < num_markers(); ++m) {
    const LayoutMarker& marker = markers[static_cast<std::size_t>(m)];
    const std::string who = fmt::format("marker layout: marker {} '{}'", m, marker.label);
    if (marker.label.empty()) throw Error(who + ": empty label");
    if (!seen.insert(marker.label).second) throw Error(who + ": duplicate label");
    if (marker.attachments.empty()) throw Error(who + ": no attachment");
    double sum = 0.0;
    for (const MarkerAttachment& a : marker.attachments) {
      if (a.joint < 0 || a.joint >= skeleton.num_joints())
        throw Error(fmt::format("{}: joint {} is not in the skeleton ({} joints)", who, a.joint,
                                skeleton.num_joints()));
      if (!std::isfinite(a.weight) || a.weight <= 0.0)
        throw Error(fmt::format("{}: weight {} must be finite and > 0", who, a.weight));
      if (!a.offset.allFinite()) throw Error(who + ": offset must be finite");
      sum += a.weight;
    }
    if (std::abs(sum - 1.0) > 1e-9) throw Error(fmt::format("{}: weights sum to {}, not 1", who, sum));
  }
}

std::string MarkerMatch::describe(const MarkerLayout& layout, const std::vector<std::string>& take_labels) const {
  std::string out = fmt::format("{} of {} layout markers found", layout.num_markers() - missing.size(),
                                layout.num_markers());
  if (!missing.empty())
    out += fmt::format("; missing: {}", list_labels(missing, [&](int m) {
                         return layout.markers[static_cast<std::size_t>(m)].label;
                       }));
  if (!extra.empty())
    out += fmt::format("; {} extra take markers: {}", extra.size(), list_labels(extra, [&](int c) {
                         return take_labels[static_cast<std::size_t>(c)];
                       }));
  if (!duplicates.empty())
    out += fmt::format("; {} unused duplicate{}: {}", duplicates.size(), duplicates.size() == 1 ? "" : "s",
                       list_labels(duplicates, [&](int c) {
                         return fmt::format("{} (column {})", take_labels[static_cast<std::size_t>(c)], c);
                       }));
  return out;
}

MarkerMatch match_markers(const MarkerLayout& layout, const std::vector<std::string>& take_labels,
                          const MatchOptions& options) {
  return match_markers(layout, take_labels, {}, options);
}

MarkerMatch match_markers(const MarkerLayout& layout, const std::vector<std::string>& take_labels,
                          const std::vector<int>& valid_samples, const MatchOptions& options) {
  const int n = static_cast<int>(take_labels.size());
  if (!valid_samples.empty() && valid_samples.size() != take_labels.size())
    throw Error(fmt::format("match_markers: {} valid-sample counts for {} take labels", valid_samples.size(), n));
  auto valid_of = [&](int c) { return valid_samples.empty() ? 0 : valid_samples[static_cast<std::size_t>(c)]; };
  const int nm = layout.num_markers();
  MarkerMatch match;
  match.take_column.assign(static_cast<std::size_t>(nm), -1);
  // 0 free, 1 chosen for a marker, 2 an unused duplicate.
  std::vector<char> used(take_labels.size(), 0);
  // Rank by rank over all layout markers, so that an exact match is never taken by another
  // marker's looser one.
  for (int rank = 3; rank >= 1; --rank) {
    for (int m = 0; m < nm; ++m) {
      if (match.take_column[static_cast<std::size_t>(m)] >= 0) continue;
      const std::string& label = layout.markers[static_cast<std::size_t>(m)].label;
      std::vector<int> candidates;
      for (int c = 0; c < n; ++c)
        if (!used[static_cast<std::size_t>(c)] && label_match_rank(take_labels[static_cast<std::size_t>(c)], label) == rank)
          candidates.push_back(c);
      if (candidates.empty()) continue;
      const std::string first_prefix = normalise_label(subject_prefix(take_labels[candidates[0]]));
      for (const int c : candidates) {
        if (normalise_label(subject_prefix(take_labels[static_cast<std::size_t>(c)])) != first_prefix)
          throw Error(fmt::format("marker '{}' matches {} take labels ('{}' and '{}'); the take holds several subjects",
                                  label, candidates.size(), take_labels[candidates[0]],
                                  take_labels[static_cast<std::size_t>(c)]));
      }
      int best = candidates[0];
      for (const int c : candidates)
        if (valid_of(c) > valid_of(best)) best = c;
      match.take_column[static_cast<std::size_t>(m)] = best;
      for (const int c : candidates) used[static_cast<std::size_t>(c)] = c == best ? 1 : 2;
    }
  }
  for (int m = 0; m < nm; ++m)
    if (match.take_column[static_cast<std::size_t>(m)] < 0) match.missing.push_back(m);
  for (int c = 0; c < n; ++c) {
    if (used[static_cast<std::size_t>(c)] == 0) match.extra.push_back(c);
    if (used[static_cast<std::size_t>(c)] == 2) match.duplicates.push_back(c);
  }
  if (!match.missing.empty() && !options.allow_missing)
    throw Error("the take's markers do not match the subject's layout: " + match.describe(layout, take_labels));
  return match;
}

MarkerMatch match_markers(const MarkerLayout& layout, const MarkerTake& take, const MatchOptions& options) {
  // A take whose label list and sample columns disagree would map markers to columns that do not exist.
  if (take.labels.size() != static_cast<std::size_t>(take.num_markers())) {
    throw Error(fmt::format("the take has {} labels for {} markers", take.labels.size(), take.num_markers()));
  }
  std::vector<int> valid(static_cast<std::size_t>(take.num_markers()));
  for (int c = 0; c < take.num_markers(); ++c) valid[static_cast<std::size_t>(c)] = take.valid_frames(c);
  return match_markers(layout, take.labels, valid, options);
}

}  // namespace kinrepair
