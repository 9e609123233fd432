// Outputs written as a set (core/file_io.h): all or none, no temporary file left by name, true
// messages for path errors, stale temporaries of killed runs removed.
#include <fcntl.h>
#include <fstream>
#include <functional>
#include <unistd.h>

#include <gtest/gtest.h>

#include "kinrepair/core/error.h"
#include "kinrepair/core/file_io.h"
#include "test_support.h"

namespace kinrepair {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const FileError& e) {
    return e.what();
  }
  return "";
}

TEST(OutputSet, NothingHasANameBeforeCommitAndEverythingAfter) {
  testing::TempDir dir;
  write_file_atomically(dir / "old.bvh", "old");
  {
    OutputSet set;
    set.add(dir / "a.c3d", "AAAA");
    set.add(dir / "old.bvh", "new");
    // Staged files are unnamed (O_TMPFILE) where the filesystem has it: the folder looks as before.
    const int probe = ::open(dir.path().c_str(), O_TMPFILE | O_WRONLY, 0600);
    if (probe >= 0) {
      ::close(probe);
      EXPECT_EQ(names_in(dir.path()), std::vector<std::string>{"old.bvh"});
    }
    EXPECT_EQ(read_file(dir / "old.bvh"), "old");
    set.commit();
  }
  EXPECT_EQ(names_in(dir.path()), (std::vector<std::string>{"a.c3d", "old.bvh"}));
  EXPECT_EQ(read_file(dir / "a.c3d"), "AAAA");
  EXPECT_EQ(read_file(dir / "old.bvh"), "new");
}

TEST(OutputSet, ALaterFailureLeavesNoneOfTheOutputs) {
  testing::TempDir dir;
  write_file_atomically(dir / "keep.json", "before");
  const std::string msg = error_of([&] {
    OutputSet set;
    set.add(dir / "a.c3d", "AAAA");
    set.add(dir / "keep.json", "after");
    set.add(dir / "no-such-folder" / "b.bvh", "BBBB");  // fails: the set dies uncommitted
    set.commit();
  });
  EXPECT_NE(msg.find("no-such-folder"), std::string::npos) << msg;
  EXPECT_NE(msg.find("does not exist"), std::string::npos) << msg;
  EXPECT_EQ(names_in(dir.path()), std::vector<std::string>{"keep.json"});
  EXPECT_EQ(read_file(dir / "keep.json"), "before");
}

TEST(OutputSet, PathErrorsSayWhatIsWrong) {
  testing::TempDir dir;
  fs::create_directory(dir / "folder");
  write_file_atomically(dir / "file", "x");
  std::string msg = error_of([&] { write_file_atomically(dir / "folder", "x"); });
  EXPECT_NE(msg.find("is a folder"), std::string::npos) << msg;
  EXPECT_EQ(msg.find("Success"), std::string::npos) << msg;
  msg = error_of([&] { write_file_atomically(dir / "file" / "out.c3d", "x"); });
  EXPECT_NE(msg.find("is not a folder"), std::string::npos) << msg;
  msg = error_of([&] { write_file_atomically(dir / "missing" / "out.c3d", "x"); });
  EXPECT_NE(msg.find("does not exist"), std::string::npos) << msg;
  msg = error_of([&] { write_file_atomically(dir / "file", "y", {dir / "file"}); });
  EXPECT_NE(msg.find("refusing to overwrite the input"), std::string::npos) << msg;
  EXPECT_EQ(read_file(dir / "file"), "x");
  msg = error_of([&] {
    OutputSet set;
    set.add(dir / "same.bvh", "1");
    set.add(dir / "." / "same.bvh", "2");
  });
  EXPECT_NE(msg.find("given twice"), std::string::npos) << msg;
  if (::geteuid() != 0) {  // root writes anywhere
    fs::create_directory(dir / "locked");
    fs::permissions(dir / "locked", fs::perms::owner_read | fs::perms::owner_exec);
    msg = error_of([&] { write_file_atomically(dir / "locked" / "out.c3d", "x"); });
    EXPECT_NE(msg.find("Permission denied"), std::string::npos) << msg;
    fs::permissions(dir / "locked", fs::perms::owner_all);
  }
  EXPECT_FALSE(fs::exists(dir / "same.bvh"));
}

// check() says what add() would of the paths themselves, and writes nothing.
TEST(OutputSet, CheckSaysThePathErrorsBeforeAnythingIsWritten) {
  testing::TempDir dir;
  fs::create_directory(dir / "folder");
  write_file_atomically(dir / "input.c3d", "x");
  const OutputSet set({dir / "input.c3d"});
  EXPECT_NO_THROW(set.check({dir / "a.c3d", dir / "a.bvh"}));
  std::string msg = error_of([&] { set.check({dir / "a.c3d", dir / "folder"}); });
  EXPECT_NE(msg.find("folder: is a folder"), std::string::npos) << msg;
  msg = error_of([&] { set.check({dir / "missing" / "a.bvh"}); });
  EXPECT_NE(msg.find("does not exist"), std::string::npos) << msg;
  msg = error_of([&] { set.check({dir / "input.c3d"}); });
  EXPECT_NE(msg.find("refusing to overwrite the input"), std::string::npos) << msg;
  msg = error_of([&] { set.check({dir / "a.c3d", dir / "." / "a.c3d"}); });
  EXPECT_NE(msg.find("given twice"), std::string::npos) << msg;
  msg = error_of([&] { set.check({fs::path()}); });
  EXPECT_NE(msg.find("empty output path"), std::string::npos) << msg;
  EXPECT_EQ(names_in(dir.path()), (std::vector<std::string>{"folder", "input.c3d"}));
}

TEST(OutputSet, TemporariesOfAKilledRunAreRemovedByTheNextWriteOfThatOutput) {
  testing::TempDir dir;
  // A pid that is not running (above the kernel's pid_max default of 4194304), one that is (ours),
  // an old-style temporary, and files that only look alike.
  const std::vector<std::string> stale = {".out.c3d.kinrepair-tmp-99999999-0a1b2c3d", ".out.c3d.tmp0123abcd"};
  const std::vector<std::string> kept = {".out.c3d.kinrepair-tmp-" + std::to_string(::getpid()) + "-00000001",
                                         ".out.c3d.tmpNOTHEX12", ".other.c3d.kinrepair-tmp-99999999-0a1b2c3d",
                                         "out.c3d.kinrepair-tmp-99999999-0a1b2c3d"};
  for (const auto& n : stale) std::ofstream(dir / n) << "half";
  for (const auto& n : kept) std::ofstream(dir / n) << "other";
  write_file_atomically(dir / "out.c3d", "full");
  for (const auto& n : stale) EXPECT_FALSE(fs::exists(dir / n)) << n;
  for (const auto& n : kept) EXPECT_TRUE(fs::exists(dir / n)) << n;
  EXPECT_EQ(read_file(dir / "out.c3d"), "full");
}

}  // namespace
}  // namespace kinrepair
