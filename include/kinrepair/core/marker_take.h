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

#include "kinrepair/core/runs.h"

namespace kinrepair {

class MarkerTake {
 public:
  MarkerTake() = default;
  MarkerTake(int frames, int markers) { resize(frames, markers); }
  // A take that owns the given samples (frame-major, frames x markers each; kinrepair::Error otherwise),
  // without allocating its own first. Labels empty strings, rate 0.
  MarkerTake(int frames, int markers, std::vector<Eigen::Vector3d> positions, std::vector<std::uint8_t> valid);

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

  // Index of the marker with this label, or -1, by label_match_rank: the best rank wins
  // ("LFHD" finds "male:LFHD", "R_ASIS" finds "RASIS"); among columns of that rank, the one with
  // the most valid samples, then the first.
  int find_marker(std::string_view label) const;
  // Number of valid samples of marker m.
  int valid_frames(int m) const { return frames_ - missing_frames(m); }

  // Number of invalid samples of marker m.
  int missing_frames(int m) const;

  // Metadata.
  std::vector<std::string> labels;  // one per marker, as in the file (prefix kept)
  double rate = 0.0;                // frames per second
  int first_frame = 1;              // number of the first frame as the file counts them
  std::string source_units = "m";   // length unit of the file it came from: "mm", "cm" or "m"
  std::string gap_rule;             // how missing samples were decided, e.g. "residual < 0"
  // The file point each column came from (0-based index among the file's points) when the take
  // holds only some of them (the markers: c3d::TakeOptions::markers_only, select_columns); empty
  // when column m is point m. Writers use it to put the columns back and leave the rest alone.
  std::vector<int> source_points;
  // The file point of column m.
  int source_point(int m) const { return source_points.empty() ? m : source_points[static_cast<std::size_t>(m)]; }

 private:
  std::size_t index(int f, int m) const { return static_cast<std::size_t>(f) * markers_ + m; }
  int frames_ = 0;
  int markers_ = 0;
  std::vector<Eigen::Vector3d> positions_;
  std::vector<std::uint8_t> valid_;
};

// A take of some columns of `take`, in the order given: samples, labels and source_points follow
// (the result's source_points name the file points of `take`'s columns). Throws kinrepair::Error
// for a column out of range or given twice.
MarkerTake select_columns(const MarkerTake& take, const std::vector<int>& columns);

// Copies every column c of `part` (samples and validity) into column part.source_point(c) of
// `whole`, whose source_points must be empty (a take of all the file's points). Throws
// kinrepair::Error when the frame counts differ, a column is out of range or the labels disagree.
void put_columns(MarkerTake& whole, const MarkerTake& part);

// The label without its subject prefix: "male:LFHD" -> "LFHD".
std::string_view strip_subject_prefix(std::string_view label);
// The subject prefix of a label, without its colon: "male:LFHD" -> "male", "LFHD" -> "".
std::string_view subject_prefix(std::string_view label);

// A label as people write it reduced to one spelling: subject prefix stripped, lower case, spaces,
// underscores and hyphens dropped ("Male:R_ASIS", "r asis", "RASIS" -> "rasis").
std::string normalise_label(std::string_view label);

// How well a take label matches a wanted label, the one rule of find_marker and match_markers:
// 3 exactly equal; 2 equal once the subject prefix is stripped from both ("male:LFHD" = "LFHD");
// 1 equal once both are normalised (normalise_label, non-empty); 0 no match. A take label that is not
// UTF-8 is also equal to its shown form (core/text.h: "M\xE9" for the Latin-1 bytes), the form a
// subject file made from the take holds.
int label_match_rank(std::string_view take_label, std::string_view wanted);

// Metres per unit for "mm", "cm", "m" (also "dm", "in", "ft"); 0 when the unit is unknown.
double metres_per_unit(std::string_view unit);

// Runs of invalid frames of one marker, as [first, last] frame indices (0-based, inclusive; core/runs.h).
using Gap = FrameRun;
std::vector<Gap> find_gaps(const MarkerTake& take, int marker);

}  // namespace kinrepair
