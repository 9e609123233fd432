// File-to-file conversion between the supported formats: the engine of `kinrepair convert`.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "kinrepair/core/error.h"

namespace kinrepair {

struct ConvertOptions {
  std::filesystem::path skeleton;  // the ASF an AMC input needs
};

struct ConvertReport {
  std::string from, to;                // format names
  std::vector<std::string> not_kept;   // what the target format cannot hold, in plain words
  Diagnostics diagnostics;             // warnings of the read
};

// Converts `input` to `output`, formats taken from the file names (see detect_format):
// C3D->C3D (rewritten as Intel float), C3D<->TRC, TRC->TRC, AMC+ASF->BVH, BVH->BVH, ASF->BVH
// (the rest pose as one frame). Writes atomically and never over the input. Throws
// kinrepair::Error for a pair it cannot convert (markers to a skeleton motion and back need
// a solve) and FileError for unreadable input.
ConvertReport convert_file(const std::filesystem::path& input, const std::filesystem::path& output,
                           const ConvertOptions& options = {});

}  // namespace kinrepair
