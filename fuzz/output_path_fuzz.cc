// libFuzzer target for the outputs' path handling (core/file_io.h OutputSet): output names made of
// any bytes, relative to a scratch folder, must be written whole or refused with kinrepair::FileError;
// afterwards the folder holds exactly the outputs (committed) or nothing (refused): no temporary file,
// no part of the set. The input's first byte picks how many outputs (1-4)
// share the rest, split at NUL bytes.
#include <cstdint>
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>
#include <unistd.h>
#include <vector>

#include "kinrepair/core/error.h"
#include "kinrepair/core/file_io.h"

namespace fs = std::filesystem;

namespace {
// The scratch folder, removed when the fuzzer exits.
struct Scratch {
  fs::path dir = fs::temp_directory_path() / ("kinrepair-output-fuzz-" + std::to_string(::getpid()));
  Scratch() { fs::create_directories(dir / "sub"); }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};
const fs::path& scratch() {
  static const Scratch s;
  return s.dir;
}

// Every file under `dir` (regular or not, folders aside), by its lexically normal path.
std::vector<fs::path> files_under(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (!it->is_directory(ec)) out.push_back(it->path().lexically_normal());
  std::sort(out.begin(), out.end());
  return out;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const int count = 1 + data[0] % 4;
  std::vector<std::string> names;
  std::string current;
  for (std::size_t i = 1; i < size && static_cast<int>(names.size()) < count; ++i) {
    if (data[i] == 0) {
      names.push_back(current);
      current.clear();
    } else {
      current.push_back(static_cast<char>(data[i]));
    }
  }
  if (static_cast<int>(names.size()) < count) names.push_back(current);
  // Stay inside the scratch folder: no absolute paths, no "..".
  for (const auto& n : names)
    if (n.empty() || n[0] == '/' || n.find("..") != std::string::npos || n.size() > 200) return 0;
  std::vector<fs::path> paths;
  for (const auto& n : names) paths.push_back(scratch() / n);
  bool committed = false;
  try {
    kinrepair::OutputSet set({scratch() / "sub"});
    for (std::size_t k = 0; k < paths.size(); ++k) set.add(paths[k], "output " + std::to_string(k) + "\n");
    set.commit();
    committed = true;
  } catch (const kinrepair::FileError&) {
  }
  // What is left is exactly the outputs when committed, nothing otherwise: no temporary, no half set.
  std::vector<fs::path> expected;
  if (committed)
    for (const auto& p : paths) expected.push_back(p.lexically_normal());
  std::sort(expected.begin(), expected.end());
  if (files_under(scratch()) != expected) std::abort();
  std::error_code ec;
  // Start the next input from the same scratch folder.
  for (const auto& e : fs::directory_iterator(scratch(), ec)) fs::remove_all(e.path(), ec);
  fs::create_directory(scratch() / "sub", ec);
  return 0;
}
