// MarkerTake: the algorithms' view of a labelled marker recording.
//
// n frames x m markers of 3D positions in metres in the lab frame, with an explicit validity
// mask (never a magic 0 or NaN). File readers produce it; everything downstream (solve, fill,
// repair, evaluation) works on it. File-specific content that the algorithms do not touch
// (C3D parameters, analog data, residuals) stays in the file objects, so that a repaired take
// can be written back losing nothing.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace kinrepair {

class MarkerTake {
 public:
  MarkerTake() = default;
  MarkerTake(int frames, int markers) { resize(frames, markers); }

  // Sets the size; all samples become invalid at the origin.
  void resize(int frames, int markers);

  int num_frames() const { return frames_; }
  int num_markers() const { return markers_; }

  // Position of marker m at frame f, metres, lab frame. Meaningful only where valid(f, m).
  Eigen::Vector3d& position(int f, int m) { return positions_[index(f, m)]; }
  const Eigen::Vector3d& position(int f, int m) const { return positions_[index(f, m)]; }
  bool valid(int f, int m) const { return valid_[index(f, m)] != 0; }
  void set_valid(int f, int m, bool v) { valid_[index(f, m)] = v ? 1 : 0; }
  // Sets a valid sample.
  void set(int f, int m, const Eigen::Vector3d& p) {
    positions_[index(f, m)] = p;
    valid_[index(f, m)] = 1;
  }

  // Frame-major storage: sample (f, m) lives at f * num_markers() + m.
  const std::vector<Eigen::Vector3d>& positions() const { return positions_; }
  std::vector<Eigen::Vector3d>& positions() { return positions_; }
  const std::vector<std::uint8_t>& valid_mask() const { return valid_; }
  std::vector<std::uint8_t>& valid_mask() { return valid_; }

  // Index of the marker with this label, or -1. Matches with and without a subject prefix:
  // "LFHD" finds "male:LFHD" and "male:LFHD" finds "LFHD". An exact match wins.
  int find_marker(std::string_view label) const;

  // Number of invalid samples of marker m.
  int missing_frames(int m) const;

  // Metadata.
  std::vector<std::string> labels;  // one per marker, as in the file (prefix kept)
  double rate = 0.0;                // frames per second
  int first_frame = 1;              // number of the first frame as the file counts them
  std::string source_units = "m";   // length unit of the file it came from: "mm", "cm" or "m"
  std::string gap_rule;             // how missing samples were decided, e.g. "residual < 0"

 private:
  std::size_t index(int f, int m) const { return static_cast<std::size_t>(f) * markers_ + m; }
  int frames_ = 0;
  int markers_ = 0;
  std::vector<Eigen::Vector3d> positions_;
  std::vector<std::uint8_t> valid_;
};

// The label without its subject prefix: "male:LFHD" -> "LFHD".
std::string_view strip_subject_prefix(std::string_view label);

// Metres per unit for "mm", "cm", "m" (also "dm", "in", "ft"); 0 when the unit is unknown.
double metres_per_unit(std::string_view unit);

// Runs of invalid frames of one marker, as [first, last] frame indices (0-based, inclusive).
struct Gap {
  int first = 0;
  int last = 0;
  int length() const { return last - first + 1; }
};
std::vector<Gap> find_gaps(const MarkerTake& take, int marker);

}  // namespace kinrepair
