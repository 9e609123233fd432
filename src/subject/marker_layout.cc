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
  return out;
}

MarkerMatch match_markers(const MarkerLayout& layout, const std::vector<std::string>& take_labels,
                          const MatchOptions& options) {
  MarkerMatch match;
  const int n = static_cast<int>(take_labels.size());
  std::vector<char> used(take_labels.size(), 0);
  for (int m = 0; m < layout.num_markers(); ++m) {
    const std::string& label = layout.markers[static_cast<std::size_t>(m)].label;
    // An exact match wins; otherwise exactly one take label may match without its prefix.
    int column = -1, loose = -1, loose_count = 0;
    for (int c = 0; c < n; ++c) {
      const std::string& t = take_labels[static_cast<std::size_t>(c)];
      if (t == label) {
        column = c;
        break;
      }
      if (strip_subject_prefix(t) == strip_subject_prefix(label)) {
        if (loose_count++ == 0) loose = c;
      }
    }
    if (column < 0 && loose_count > 1)
      throw Error(fmt::format("marker '{}' matches {} take labels ('{}' and others); the take holds several "
                              "subjects", label, loose_count, take_labels[static_cast<std::size_t>(loose)]));
    if (column < 0) column = loose;
    match.take_column.push_back(column);
    if (column < 0) {
      match.missing.push_back(m);
    } else {
      used[static_cast<std::size_t>(column)] = 1;
    }
  }
  for (int c = 0; c < n; ++c)
    if (!used[static_cast<std::size_t>(c)]) match.extra.push_back(c);
  if (!match.missing.empty() && !options.allow_missing)
    throw Error("the take's markers do not match the subject's layout: " + match.describe(layout, take_labels));
  return match;
}

MarkerMatch match_markers(const MarkerLayout& layout, const MarkerTake& take, const MatchOptions& options) {
  // A take whose label list and sample columns disagree would map markers to columns that do not exist.
  if (take.labels.size() != static_cast<std::size_t>(take.num_markers())) {
    throw Error(fmt::format("the take has {} labels for {} markers", take.labels.size(), take.num_markers()));
  }
  return match_markers(layout, take.labels, options);
}

}  // namespace kinrepair
