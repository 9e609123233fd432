// Marker layout: which joints each marker is skinned to, and matching a take's labels to it.
//
// A marker m is attached to one or more joints i with weights w_i (summing to 1) and a local
// offset Z_i in that joint's frame (skeleton units). With G_i the global transform of joint i
// (forward_kinematics), linear blend skinning puts the marker at
//   x_m = sum_i w_i * (G_i * Z_i)          (skeleton space; see subject.h for the lab transform).
// A rigid marker (the usual case) has a single attachment with weight 1.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "kinrepair/skeleton/skeleton.h"

namespace kinrepair {

class MarkerTake;

struct MarkerAttachment {
  int joint = 0;                                     // joint index in the subject's skeleton
  double weight = 1.0;                               // blend weight, > 0
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // in the joint's frame, skeleton units
};

struct LayoutMarker {
  std::string label;  // without subject prefix, e.g. "LFHD"
  std::vector<MarkerAttachment> attachments;
};

struct MarkerLayout {
  std::vector<LayoutMarker> markers;

  int num_markers() const { return static_cast<int>(markers.size()); }
  // Index of the marker with exactly this label, or -1 (a subject prefix is stripped first).
  int find(std::string_view label) const;
  // Each marker's main joint: the joint of its attachment of largest weight (the first on ties), -1 for
  // a marker without attachments. The repair counts a marker as that joint's own.
  std::vector<int> main_joints() const;
  // Throws kinrepair::Error naming the marker when: a label is empty or duplicated, a marker has
  // no attachment, an attachment's joint is outside the skeleton, a weight is not finite and > 0,
  // the weights of a marker do not sum to 1 (within 1e-9), or an offset is not finite.
  void validate(const Skeleton& skeleton) const;
};

// Result of matching a take's labels to a layout.
struct MarkerMatch {
  // Per layout marker: the take column holding it, or -1 when it is missing (allowed only with
  // MatchOptions::allow_missing).
  std::vector<int> take_column;
  std::vector<int> missing;  // layout indices without a take column
  std::vector<int> extra;    // take columns that no layout marker uses (allowed, reported)
  // Take columns that matched a layout marker as well as its chosen column but were not chosen
  // (fewer valid samples, or later on a tie): unused, like `extra`, and listed apart from it.
  std::vector<int> duplicates;
  // One line: "41 of 41 layout markers found; 2 extra take markers: C7x, T10x; 1 unused duplicate:
  // LFHD (column 7)".
  std::string describe(const MarkerLayout& layout, const std::vector<std::string>& take_labels) const;
};

struct MatchOptions {
  // Layout markers absent from the take are reported in MarkerMatch::missing instead of an error
  // (the solver then treats them as never observed).
  bool allow_missing = false;
};

// Finds each layout marker's column among `take_labels` by label_match_rank (core/marker_take.h),
// the best rank first: the exact label (3), then the label with the subject prefix stripped from
// either side ("male:LFHD" = "LFHD", 2), then the normalised label (case, spaces, underscores and
// hyphens ignored: "R_ASIS" = "r asis" = "RASIS", 1). A column chosen for one layout marker is not
// offered to a later rank of another. Several columns of the best rank are duplicates of one
// marker (Qualisys exports hold a set more than once): the one with the most valid samples is
// used (ties: the first) and the others go to MarkerMatch::duplicates, except when their subject
// prefixes differ (compared normalised: "a:LFHD", "b:LFHD" are two subjects), which throws
// kinrepair::Error. Also throws when layout markers are missing and not allowed; the message
// lists the missing labels and the take labels that are not in the layout. `valid_samples`
// (one per take label, or empty: all equal) decides between duplicates.
MarkerMatch match_markers(const MarkerLayout& layout, const std::vector<std::string>& take_labels,
                          const MatchOptions& options = {});
MarkerMatch match_markers(const MarkerLayout& layout, const std::vector<std::string>& take_labels,
                          const std::vector<int>& valid_samples, const MatchOptions& options);
// The take's labels, duplicates decided by each column's valid samples.
MarkerMatch match_markers(const MarkerLayout& layout, const MarkerTake& take, const MatchOptions& options = {});

}  // namespace kinrepair
