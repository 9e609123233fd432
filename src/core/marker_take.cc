#include "kinrepair/core/marker_take.h"

#include <algorithm>
#include <cctype>

namespace kinrepair {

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

int MarkerTake::find_marker(std::string_view label) const {
  for (int m = 0; m < markers_; ++m) {
    if (labels[m] == label) return m;
  }
  const std::string_view bare = strip_subject_prefix(label);
  for (int m = 0; m < markers_; ++m) {
    if (strip_subject_prefix(labels[m]) == bare) return m;
  }
  return -1;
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
  std::vector<Gap> gaps;
  const int n = take.num_frames();
  for (int f = 0; f < n;) {
    if (take.valid(f, marker)) {
      ++f;
      continue;
    }
    int last = f;
    while (last + 1 < n && !take.valid(last + 1, marker)) ++last;
    gaps.push_back({f, last});
    f = last + 1;
  }
  return gaps;
}

}  // namespace kinrepair
