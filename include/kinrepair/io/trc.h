// TRC marker files (Motion Analysis / Cortex / EVaRT, OpenSim, BTK, Kaydara FiLMBOX).
//
// A TRC file is text: a 5-line header, then one row per frame.
//   1  PathFileType  4  (X/Y/Z)  <file name>
//   2  DataRate CameraRate NumFrames NumMarkers Units OrigDataRate OrigDataStartFrame OrigNumFrames
//   3  the values of the keys of line 2
//   4  Frame#  Time  <label 1>  .  .  <label 2>  .  .      (one label per 3 columns)
//   5  .       .     X1 Y1 Z1 X2 Y2 Z2 ...
//   6+ (usually one blank line) then  <frame>  <time>  x1 y1 z1 x2 y2 z2 ...
// Cells are tab-separated (a line without any tab is split on runs of spaces). A blank or NaN
// cell is a missing coordinate. See docs/trc.md for the dialects and every rule.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "kinrepair/core/error.h"
#include "kinrepair/core/marker_take.h"

namespace kinrepair::trc {

// One TRC file: the marker data plus what the header and the first two columns held, so that a
// (repaired) take can be written back in the same shape.
struct TrcFile {
  // The markers, in metres. take.rate, take.first_frame, take.labels and take.source_units are
  // authoritative when writing: serialize() takes NumFrames, NumMarkers and DataRate from here.
  MarkerTake take;

  // Line 1: "PathFileType <path_file_type> <coordinate_format> <file_name>".
  std::string path_file_type = "4";
  std::string coordinate_format = "(X/Y/Z)";
  std::string file_name;  // the name the writing program recorded (often a full Windows path)

  // Lines 2-3, as the header said (NumFrames/NumMarkers may disagree with the data; the data wins
  // and a warning says so). Absent or unreadable optional values are std::nullopt.
  double data_rate = 0.0;  // frames per second (also in take.rate)
  std::optional<double> camera_rate;
  std::optional<long long> num_frames;
  std::optional<long long> num_markers;
  std::string units = "mm";  // as spelled in the file (also in take.source_units)
  std::optional<double> orig_data_rate;
  std::optional<long long> orig_data_start_frame;
  std::optional<long long> orig_num_frames;
  // Header keys this reader does not know, with their values, in file order.
  std::vector<std::pair<std::string, std::string>> extra_header;

  // Per data row: the Frame# and Time columns (one entry per frame of take, when read).
  std::vector<int> frame_numbers;
  std::vector<double> times;  // seconds

  // Whether the file used CRLF line ends; serialize() writes the same.
  bool crlf = false;
};

// Parses TRC text held in memory. `name_for_messages` names the file in errors and warnings.
// Positions become metres (Units: mm, cm, dm, m, in, ft, any case); source_units keeps the unit.
// Warnings (may be null) report: header counts that disagree with the data, a missing Units key
// (mm assumed), markers without a label (named "Marker<k>"), frame numbers that do not count up
// by one, a truncated last row (dropped) and header key/value count mismatches.
// Throws FileError naming file, line and what was expected for: an empty or truncated header, a
// first line that is not "PathFileType", a missing or non-positive DataRate, an unknown unit, a
// non-number cell, a marker with some but not all of X/Y/Z (except in a truncated last row),
// |coordinate| > 1e12 m, a frame number outside int, and a take too large for the size of the
// text (rows of wildly different lengths); nothing is allocated from the header counts.
TrcFile parse(std::string_view text, const std::string& name_for_messages, Diagnostics* diagnostics);

// Reads and parses a TRC file (see parse()). Throws FileError when it cannot be read or parsed.
TrcFile read(const std::filesystem::path& path, Diagnostics* diagnostics);

// The TRC text of `file`: tab-separated, blank cells for missing samples, coordinates in
// file.units with 12 significant digits (within 1e-6 units of the take for |v| < 1e6 units),
// times and rates in shortest round-trip form. Frame# and Time come from frame_numbers and times
// when they have one entry per frame, otherwise from take.first_frame and take.rate
// (time = (frame - 1) / rate). Empty labels are written as "Marker<k>"; tabs and line breaks
// inside labels become spaces. Throws kinrepair::Error for a unit metres_per_unit() does not
// know, a rate that is not positive and finite, or labels that do not match the marker count.
std::string serialize(const TrcFile& file);

// Writes serialize(file) to `path` with write_file_atomically (never over one of `inputs`). An
// empty file_name is recorded as the file name of `path`. Throws FileError (I/O) or Error.
void write(const std::filesystem::path& path, const TrcFile& file,
           const std::vector<std::filesystem::path>& inputs = {});

// A TrcFile for writing a take that came from elsewhere (e.g. C3D): units are take.source_units
// when it is mm, cm or m, else mm; rates from take.rate; frame numbers from take.first_frame.
TrcFile from_marker_take(const MarkerTake& take);

}  // namespace kinrepair::trc
