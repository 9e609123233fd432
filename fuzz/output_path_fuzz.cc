// libFuzzer target for the outputs' path handling (core/file_io.h OutputSet): output names made of
// any bytes, relative to a scratch folder, must be written whole or refused with kinrepair::FileError;
// no temporary file may stay behind either way. The input's first byte picks how many outputs (1-4)
// share the rest, split at NUL bytes.
#include <cstdint>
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

bool has_temporary(const fs::path& dir) {
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->path().filename().string().find(".kinrepair-tmp-") != std::string::npos) return true;
  return false;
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
  if (has_temporary(scratch())) std::abort();
  std::error_code ec;
  if (committed) {
    for (std::size_t k = 0; k < paths.size(); ++k)
      if (!fs::is_regular_file(paths[k], ec)) std::abort();
  }
  // Start the next input from the same scratch folder.
  for (const auto& e : fs::directory_iterator(scratch(), ec))
    if (e.path().filename() != "sub") fs::remove_all(e.path(), ec);
  return 0;
}
