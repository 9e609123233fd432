#include "kinrepair/core/marker_take.h"
#include "kinrepair/core/text.h"

#include <algorithm>
#include <cctype>

#include <fmt/format.h>

#include "kinrepair/core/error.h"

namespace kinrepair {

MarkerTake::MarkerTake(int frames, int markers, std::vector<Eigen::Vector3d> positions, std::vector<std::uint8_t> valid)
    : frames_(frames), markers_(markers), positions_(std::move(positions)), valid_(std::move(valid)) {
  const std::size_t n = static_cast<std::size_t>(frames) * markers;
  if (frames < 0 || markers < 0 || positions_.size() != n || valid_.size() != n)
    throw Error(fmt::format("MarkerTake: {} positions and {} validity flags for {} frames x {} markers",
                            positions_.size(), valid_.size(), frames, markers));
  labels.resize(static_cast<std::size_t>(markers));
}

void MarkerTake::resize(int frames, int markers) {
  frames_ = frames;
  markers_ = markers;
  const std::size_t n = static_cast<std::size_t>(frames) * markers;
  positions_.assign(n, Eigen::Vector3d::Zero());
  valid_.assign(n, 0);
  labels.resize(markers);
}

std::string_view strip_subject_prefix(std::string_view label) {
  const auto colon = label.rfind(':');
  return colon == std::string_view::npos ? label : label.substr(colon + 1);
}

std::string_view subject_prefix(std::string_view label) {
  const auto colon = label.rfind(':');
  return colon == std::string_view::npos ? std::string_view() : label.substr(0, colon);
}

std::string normalise_label(std::string_view label) {
  std::string out;
  for (const char c : strip_subject_prefix(label)) {
    if (c == ' ' || c == '_' || c == '-' || c == '\t') continue;
    out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  }
  return out;
}

int label_match_rank(std::string_view take_label, std::string_view wanted) {
  if (take_label == wanted) return 3;
  // A subject file can only hold the shown form of a label that is not UTF-8 (JSON is UTF-8).
  if (!is_utf8(take_label) && printable_utf8(take_label) == wanted) return 3;
  if (strip_subject_prefix(take_label) == strip_subject_prefix(wanted)) return 2;
  const std::string a = normalise_label(take_label);
  return !a.empty() && a == normalise_label(wanted) ? 1 : 0;
}

int MarkerTake::find_marker(std::string_view label) const {
  int best = -1, best_rank = 0, best_valid = -1;
  for (int m = 0; m < markers_ && m < static_cast<int>(labels.size()); ++m) {
    const int rank = label_match_rank(labels[static_cast<std::size_t>(m)], label);
    if (rank == 0 || rank < best_rank) continue;
    // Duplicates of one rank: the column that saw the marker most often.
    const int v = valid_frames(m);
    if (rank > best_rank || v > best_valid) best = m, best_rank = rank, best_valid = v;
  }
  return best;
}

MarkerTake select_columns(const MarkerTake& take, const std::vector<int>& columns) {
  const int n = take.num_frames();
  const int k = static_cast<int>(columns.size());
  std::vector<char> seen(static_cast<std::size_t>(take.num_markers()), 0);
  for (const int c : columns) {
    if (c < 0 || c >= take.num_markers())
      throw Error(fmt::format("select_columns: column {} is not in a take of {} markers", c, take.num_markers()));
    if (seen[static_cast<std::size_t>(c)]++) throw Error(fmt::format("select_columns: column {} given twice", c));
  }
  MarkerTake out(n, k);
  for (int f = 0; f < n; ++f)
    for (int j = 0; j < k; ++j) {
      const int c = columns[static_cast<std::size_t>(j)];
      out.position(f, j) = take.position(f, c);
      out.set_valid(f, j, take.valid(f, c));
    }
  out.source_points.resize(static_cast<std::size_t>(k));
  for (int j = 0; j < k; ++j) {
    const int c = columns[static_cast<std::size_t>(j)];
    out.labels[static_cast<std::size_t>(j)] = static_cast<std::size_t>(c) < take.labels.size() ? take.labels[c] : "";
    out.source_points[static_cast<std::size_t>(j)] = take.source_point(c);
  }
  out.rate = take.rate;
  out.first_frame = take.first_frame;
  out.source_units = take.source_units;
  out.gap_rule = take.gap_rule;
  return out;
}

void put_columns(MarkerTake& whole, const MarkerTake& part) {
  if (!whole.source_points.empty()) throw Error("put_columns: the whole take is itself a selection of columns");
  if (whole.num_frames() != part.num_frames())
    throw Error(fmt::format("put_columns: {} frames into a take of {}", part.num_frames(), whole.num_frames()));
  if (!part.source_points.empty() && part.source_points.size() != static_cast<std::size_t>(part.num_markers()))
    throw Error(fmt::format("put_columns: {} source points for {} columns", part.source_points.size(), part.num_markers()));
  for (int c = 0; c < part.num_markers(); ++c) {
    const int p = part.source_point(c);
    if (p < 0 || p >= whole.num_markers())
      throw Error(fmt::format("put_columns: column {} comes from point {}, not in a take of {}", c, p, whole.num_markers()));
    if (static_cast<std::size_t>(c) < part.labels.size() && static_cast<std::size_t>(p) < whole.labels.size() &&
        part.labels[c] != whole.labels[p])
      throw Error(fmt::format("put_columns: column {} is '{}' but point {} is '{}'", c, part.labels[c], p, whole.labels[p]));
    for (int f = 0; f < part.num_frames(); ++f) {
      whole.position(f, p) = part.position(f, c);
      whole.set_valid(f, p, part.valid(f, c));
    }
  }
}

int MarkerTake::missing_frames(int m) const {
  int missing = 0;
  for (int f = 0; f < frames_; ++f) missing += valid(f, m) ? 0 : 1;
  return missing;
}

double metres_per_unit(std::string_view unit) {
  std::string u(unit);
  std::transform(u.begin(), u.end(), u.begin(), [](unsigned char c) { return std::tolower(c); });
  if (u == "mm") return 1e-3;
  if (u == "cm") return 1e-2;
  if (u == "dm") return 1e-1;
  if (u == "m") return 1.0;
  if (u == "in" || u == "inch" || u == "inches") return 0.0254;
  if (u == "ft") return 0.3048;
  return 0.0;
}

std::vector<Gap> find_gaps(const MarkerTake& take, int marker) {
  return find_runs(take.num_frames(), [&](int f) { return !take.valid(f, marker); });
}

}  // namespace kinrepair
