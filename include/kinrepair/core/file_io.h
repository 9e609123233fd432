// Whole-file reads and safe writes shared by every format.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace kinrepair {

// Reads a whole file into memory. Throws FileError naming the path when it cannot be opened or
// read. Mocap files are read whole: it is the fastest way (one read call) and every parser
// then checks its offsets against the real size, so a lying header cannot cause big allocations.
std::string read_file(const std::filesystem::path& path);

struct WriteOptions {
  // Refuse to write over an existing file of the same identity as any of these inputs.
  bool allow_overwrite_input = false;
};

// Writes `bytes` to a temporary file beside `path`, flushes it and renames it into place, so a
// failed or interrupted write never leaves a half file and never destroys an existing one.
// Throws FileError when `path` is one of `inputs` (same file on disk) unless allowed.
void write_file_atomically(const std::filesystem::path& path, std::string_view bytes,
                           const std::vector<std::filesystem::path>& inputs = {},
                           const WriteOptions& options = {});

}  // namespace kinrepair
