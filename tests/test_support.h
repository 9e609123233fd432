// Helpers shared by the tests: where the real data is, temporary folders, running the CLI.
#pragma once

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace kinrepair::testing {

// The shared real-data folder (CMake setting KINREPAIR_DATA_DIR, default ../shared/data).
std::filesystem::path data_dir();
bool have_data();
// Path of a file under the data folder.
std::filesystem::path data_file(const std::string& relative);

// A fresh empty folder for this test, removed when the object dies.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// Result of running the kinrepair CLI.
struct CliResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};
// A path quoted for the shell (single quotes; embedded single quotes escaped).
std::string quoted(const std::filesystem::path& path);

// Runs the built kinrepair executable with the given argument string (shell-quoted by the caller).
CliResult run_cli(const std::string& args);

}  // namespace kinrepair::testing

// Skips the current test, saying so, when the shared data folder is absent.
#define KINREPAIR_REQUIRE_DATA()                                                               \
  do {                                                                                         \
    if (!::kinrepair::testing::have_data())                                                    \
      GTEST_SKIP() << "shared data not found at " << ::kinrepair::testing::data_dir()          \
                   << " (set -DKINREPAIR_DATA_DIR=...)";                                       \
  } while (0)
