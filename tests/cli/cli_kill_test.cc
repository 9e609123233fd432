// A real `kinrepair repair` killed with SIGKILL while it writes its outputs, again and again: no
// half file, no stray temporary file (or only a named one that the next run removes), the input
// untouched. KINREPAIR_TEST_WRITE_PAUSE_US slows each write chunk and each rename down so that the
// kills land inside the writing, aimed by watching the process's open unnamed files.
#include <chrono>
#include <csignal>
#include <fcntl.h>
#include <filesystem>
#include <random>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "kinrepair/core/file_io.h"
#include "test_support.h"

namespace kinrepair {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const std::vector<std::string> kOutputs = {"out.c3d", "out.bvh", "out.json", "out.html"};

pid_t start_repair(const fs::path& dir, unsigned pause_us) {
  const std::string take = (dir / "take.c3d").string();
  std::vector<std::string> args = {KINREPAIR_CLI_PATH, "repair", take, "--template", "cmu41", "--threads", "1",
                                   "-q", "-o", (dir / "out.c3d").string(), "--bvh", (dir / "out.bvh").string(),
                                   "--json", (dir / "out.json").string(), "--report", (dir / "out.html").string()};
  const std::string pause = std::to_string(pause_us);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::setenv("KINREPAIR_TEST_WRITE_PAUSE_US", pause.c_str(), 1);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 1);
    ::dup2(null, 2);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

// Open files of `pid` that have no name yet (O_TMPFILE: "/dir/#123 (deleted)") in `dir`.
int unnamed_files(pid_t pid, const fs::path& dir) {
  int n = 0;
  std::error_code ec;
  for (fs::directory_iterator it("/proc/" + std::to_string(pid) + "/fd", ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code lec;
    const std::string target = fs::read_symlink(it->path(), lec).string();
    if (!lec && target.rfind(dir.string() + "/#", 0) == 0) ++n;
  }
  return n;
}

// A rename over an existing output is under way (its named temporary is there).
bool has_named_temporary(const fs::path& dir) {
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->path().filename().string().find(".kinrepair-tmp-") != std::string::npos) return true;
  return false;
}

bool running(pid_t pid) {
  int status = 0;
  return ::waitpid(pid, &status, WNOHANG) == 0;
}

TEST(CliKillSlow, KilledWhileWritingLeavesWholeOutputsOrNoneAndNoStrayFile) {
  KINREPAIR_REQUIRE_DATA();
  testing::TempDir dir;
  fs::copy_file(testing::data_file("takes/hdm05-dg/HDM_dg_06-03_03_120.c3d"), dir / "take.c3d");
  const std::string input = read_file(dir / "take.c3d");
  // The outputs of a run left alone (C3D and BVH are the same bytes every run; JSON and HTML carry
  // timings, so they are checked for being whole).
  {
    const pid_t pid = start_repair(dir.path(), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  }
  const std::string c3d = read_file(dir / "out.c3d"), bvh = read_file(dir / "out.bvh");
  ASSERT_GT(c3d.size(), 10000u);

  auto check = [&](const std::string& when, bool allow_named_temporaries) {
    EXPECT_EQ(read_file(dir / "take.c3d"), input) << when;
    for (const auto& e : fs::directory_iterator(dir.path())) {
      const std::string name = e.path().filename().string();
      if (name == "take.c3d") continue;
      if (name == "out.c3d") {
        EXPECT_EQ(read_file(e.path()), c3d) << when;
      } else if (name == "out.bvh") {
        EXPECT_EQ(read_file(e.path()), bvh) << when;
      } else if (name == "out.json") {
        EXPECT_NO_THROW({ const auto parsed = nlohmann::json::parse(read_file(e.path())); (void)parsed; }) << when;
      } else if (name == "out.html") {
        const std::string html = read_file(e.path());
        EXPECT_EQ(html.substr(html.size() - 8), "</html>\n") << when;
      } else {
        // Only the named temporary of a rename over an existing output, and only then.
        EXPECT_TRUE(allow_named_temporaries && name.find(".kinrepair-tmp-") != std::string::npos)
            << when << ": stray " << name;
      }
    }
  };

  std::mt19937 rng(23);
  int kills = 0, in_writes = 0, in_renames = 0;
  for (int round = 0; round < 24; ++round) {
    // Half the rounds start with no outputs (each is linked in under its name), half over the last
    // run's (each renamed over the old one).
    const bool fresh = round % 2 == 0;
    if (fresh)
      for (const auto& o : kOutputs) fs::remove(dir / o);
    const pid_t pid = start_repair(dir.path(), 30000);
    // Aim: k unnamed files open (the k-th output being written, k = 1..4), or the renames under way
    // (the first output in place; over old outputs, a named temporary there).
    const int aim = round % 6;
    const auto deadline = Clock::now() + std::chrono::seconds(60);
    bool hit = false;
    while (running(pid) && Clock::now() < deadline) {
      if (aim < 4 ? unnamed_files(pid, dir.path()) >= aim + 1
                  : (fresh ? fs::exists(dir / "out.c3d") : has_named_temporary(dir.path()))) {
        hit = true;
        break;
      }
      std::this_thread::sleep_for(std::chrono::microseconds(300));
    }
    std::this_thread::sleep_for(std::chrono::microseconds(rng() % 30000));
    if (running(pid)) {
      ::kill(pid, SIGKILL);
      ++kills;
      if (hit) ++(aim < 4 ? in_writes : in_renames);
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    check("round " + std::to_string(round), !fresh);
  }
  EXPECT_GE(kills, 18);
  EXPECT_GE(in_writes, 12);
  EXPECT_GE(in_renames, 3);
  // The next complete run leaves exactly the four outputs, whole, and removes any named temporary.
  const pid_t pid = start_repair(dir.path(), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  check("after a complete run", false);
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir.path())) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"out.bvh", "out.c3d", "out.html", "out.json", "take.c3d"}));
}

}  // namespace
}  // namespace kinrepair
