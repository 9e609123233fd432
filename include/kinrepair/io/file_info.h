// What a mocap file holds, in one summary: the engine of `kinrepair info`.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "kinrepair/core/marker_take.h"

namespace kinrepair {

enum class FileFormat { kUnknown, kC3d, kTrc, kBvh, kAsf, kAmc };

// "C3D", "TRC", "BVH", "ASF", "AMC" or "unknown".
std::string_view format_name(FileFormat format);

// The format of a file from its extension (case-insensitive); a file with another extension
// whose second byte is 0x50 is taken as C3D. kUnknown when neither tells.
FileFormat detect_format(const std::filesystem::path& path);

struct MarkerInfo {
  std::string label;
  int missing_frames = 0;
  int gaps = 0;
  int longest_gap = 0;  // frames
  std::string role = "marker";  // point_role_name (io/point_roles.h): marker, model-output, unlabelled, never-valid
};

struct EventInfo {
  std::string label;
  std::string context;
  double time = 0.0;  // seconds
};

// A summary of one file. Counts that a format does not have stay 0 / empty.
struct FileInfo {
  std::string path;
  FileFormat format = FileFormat::kUnknown;
  std::string format_detail;  // e.g. "Intel, float storage"
  int frames = 0;
  int first_frame = 1;
  double rate = 0.0;          // frames per second
  std::string units;          // length unit of the file
  int analog_channels = 0;
  double analog_rate = 0.0;
  std::vector<EventInfo> events;
  std::string gap_rule;       // how missing marker samples were decided
  std::vector<MarkerInfo> markers;  // every point of a marker file, whatever its role
  std::vector<std::string> joints;  // skeleton files
  int channels = 0;                 // skeleton files: motion channels per frame
  std::vector<std::string> warnings;
};

struct DescribeOptions {
  // The ASF skeleton an AMC file needs.
  std::filesystem::path skeleton;
};

// Reads `path` (any supported format) and summarises it. Throws FileError for unreadable
// input, kinrepair::Error for an unknown format or an AMC without its skeleton.
FileInfo describe_file(const std::filesystem::path& path, const DescribeOptions& options = {});

// The summary as JSON: format, frames, first_frame, rate, units, analog_channels, analog_rate,
// events [{label, context, time}], markers [{label, role, missing_frames, gaps, longest_gap}] and
// roles {marker, model-output, unlabelled, never-valid: count} (marker files), joints [names]
// (skeleton files), gap_rule, warnings; pretty-printed with `indent` spaces (-1: on one line), file
// text made valid UTF-8 (core/text.h).
std::string to_json_text(const FileInfo& info, int indent = 2);

// The summary as a readable text table.
std::string to_text(const FileInfo& info);

}  // namespace kinrepair
