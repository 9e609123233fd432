#include "kinrepair/core/file_io.h"

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <random>
#include <unistd.h>

#include <fmt/format.h>

#include "kinrepair/core/error.h"

namespace kinrepair {

std::string read_file(const std::filesystem::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw FileError(path.string(), {}, fmt::format("cannot open: {}", std::strerror(errno)));
  // Size the buffer once from the file size (one read call, no regrowth); keep reading past it
  // in case the file grew or is not a regular file.
  std::string data;
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec && size > 0) {
    data.resize(static_cast<std::size_t>(size));
    data.resize(std::fread(data.data(), 1, data.size(), f));
  }
  char buffer[1 << 16];
  while (!std::ferror(f) && !std::feof(f)) {
    const std::size_t got = std::fread(buffer, 1, sizeof buffer, f);
    data.append(buffer, got);
    if (got == 0) break;
  }
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) throw FileError(path.string(), {}, "read error");
  return data;
}

namespace {

namespace fs = std::filesystem;

constexpr const char* kTempTag = ".kinrepair-tmp-";

// Tests set KINREPAIR_TEST_WRITE_PAUSE_US to slow every write chunk and rename down, so that a kill
// can be aimed at any point of writing the outputs (tests/core/output_set_test.cc).
unsigned write_pause_us() {
  static const unsigned us = [] {
    const char* v = std::getenv("KINREPAIR_TEST_WRITE_PAUSE_US");
    return v ? static_cast<unsigned>(std::strtoul(v, nullptr, 10)) : 0u;
  }();
  return us;
}
void test_pause() {
  if (const unsigned us = write_pause_us()) ::usleep(us);
}

fs::path folder_of(const fs::path& path) { return path.has_parent_path() ? path.parent_path() : fs::path("."); }

std::string errno_text(int err) { return std::strerror(err); }

// Whether the process that named a temporary file may still be running (then it is left alone).
bool process_alive(long pid) {
  if (pid <= 0) return false;
  if (pid == static_cast<long>(::getpid())) return true;
  return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM;
}

// Removes the temporary files a killed run left for `path`: ".<name>.kinrepair-tmp-<pid>-<hex>" of a
// process that is gone, and ".<name>.tmpXXXXXXXX" (eight hex digits) of earlier versions.
void remove_stale_temporaries(const fs::path& path) {
  const std::string name = path.filename().string();
  const std::string ours = "." + name + kTempTag, old = "." + name + ".tmp";
  std::error_code ec;
  for (fs::directory_iterator it(folder_of(path), ec), end; !ec && it != end; it.increment(ec)) {
    const std::string entry = it->path().filename().string();
    bool stale = false;
    if (entry.rfind(ours, 0) == 0) {
      const std::string rest = entry.substr(ours.size());
      const std::size_t dash = rest.find('-');
      if (dash != std::string::npos && dash > 0 && rest.find_first_not_of("0123456789") == dash)
        stale = !process_alive(std::strtol(rest.substr(0, dash).c_str(), nullptr, 10));
    } else if (entry.rfind(old, 0) == 0 && entry.size() == old.size() + 8) {
      stale = entry.find_first_not_of("0123456789abcdef", old.size()) == std::string::npos;
    }
    std::error_code rec;
    if (stale && it->is_regular_file(rec)) fs::remove(it->path(), rec);
  }
}

fs::path temporary_name(const fs::path& path) {
  std::random_device rd;
  return folder_of(path) / fmt::format(".{}{}{}-{:08x}", path.filename().string(), kTempTag, ::getpid(), rd());
}

// Writes all of `bytes` to `fd` and flushes it to disk; returns 0 or the errno of the failure.
int write_all(int fd, std::string_view bytes) {
  // Chunks of 1 MiB, so that the test pause (above) falls inside a file's write too.
  constexpr std::size_t kChunk = 1 << 20;
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t w = ::write(fd, bytes.data() + written, std::min(kChunk, bytes.size() - written));
    if (w < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    written += static_cast<std::size_t>(w);
    test_pause();
  }
  return ::fsync(fd) != 0 ? errno : 0;
}

void sync_folder(const fs::path& folder) {
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

}  // namespace

OutputSet::OutputSet(std::vector<fs::path> inputs, WriteOptions options)
    : inputs_(std::move(inputs)), options_(options) {}

OutputSet::~OutputSet() { discard(); }

void OutputSet::discard() {
  for (Staged& s : staged_) {
    if (s.fd >= 0) ::close(s.fd);
    s.fd = -1;
    std::error_code ec;
    if (!s.temporary.empty() && !committed_) fs::remove(s.temporary, ec);
  }
  staged_.clear();
}

void OutputSet::check(const std::vector<fs::path>& paths) const {
  for (std::size_t i = 0; i < paths.size(); ++i) {
    check_path(paths[i]);
    std::error_code ec;
    for (std::size_t j = 0; j < i; ++j)
      if (fs::absolute(paths[j], ec).lexically_normal() == fs::absolute(paths[i], ec).lexically_normal() ||
          (fs::exists(paths[i], ec) && fs::equivalent(paths[j], paths[i], ec)))
        throw FileError(paths[i].string(), {}, "given twice as an output of this run");
  }
}

void OutputSet::check_path(const fs::path& path) const {
  const std::string p = path.string();
  if (path.empty()) throw FileError("(output)", {}, "empty output path");
  if (committed_) throw FileError(p, {}, "the output set was already committed");
  std::error_code ec;
  // Say what is wrong with the path itself before touching the disk.
  const fs::file_status st = fs::status(path, ec);
  if (fs::is_directory(st)) throw FileError(p, {}, "is a folder, not a file: give a file name for this output");
  const fs::path folder = folder_of(path);
  const fs::file_status fst = fs::status(folder, ec);
  if (!fs::exists(fst)) throw FileError(p, {}, fmt::format("the folder {} does not exist", folder.string()));
  if (!fs::is_directory(fst)) throw FileError(p, {}, fmt::format("{} is not a folder", folder.string()));
  if (fs::exists(st) && !options_.allow_overwrite_input) {
    for (const auto& input : inputs_)
      if (fs::equivalent(path, input, ec))
        throw FileError(p, {}, "refusing to overwrite the input file (choose another output path)");
  }
  for (const Staged& s : staged_)
    if (s.path == path || (fs::exists(st) && fs::equivalent(s.path, path, ec)) ||
        fs::absolute(s.path, ec).lexically_normal() == fs::absolute(path, ec).lexically_normal())
      throw FileError(p, {}, "given twice as an output of this run");
}

void OutputSet::add(const fs::path& path, std::string_view bytes) {
  check_path(path);
  const std::string p = path.string();
  std::error_code ec;
  const fs::path folder = folder_of(path);
  remove_stale_temporaries(path);

  Staged s;
  s.path = path;
  // An unnamed file first: nothing of it survives a kill. Filesystems without O_TMPFILE answer
  // EOPNOTSUPP (or EISDIR on old kernels); they get a named file the next run cleans up.
  int fd = ::open(folder.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666);
  if (fd < 0 && (errno == EOPNOTSUPP || errno == EISDIR || errno == EINVAL || errno == ENOENT)) {
    s.temporary = temporary_name(path);
    fd = ::open(s.temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  }
  if (fd < 0) {
    const int err = errno;
    throw FileError(p, {}, fmt::format("cannot create the file in {}: {}", folder.string(), errno_text(err)));
  }
  if (const int err = write_all(fd, bytes); err != 0) {
    ::close(fd);
    if (!s.temporary.empty()) fs::remove(s.temporary, ec);
    throw FileError(p, {}, fmt::format("write failed: {}", errno_text(err)));
  }
  if (!s.temporary.empty()) {
    if (::close(fd) != 0) {
      const int err = errno;
      fs::remove(s.temporary, ec);
      throw FileError(p, {}, fmt::format("write failed: {}", errno_text(err)));
    }
  } else {
    s.fd = fd;
  }
  staged_.push_back(std::move(s));
}

void OutputSet::commit() {
  if (committed_) return;
  std::vector<fs::path> placed;
  auto undo = [&] {
    std::error_code ec;
    for (const auto& q : placed) fs::remove(q, ec);
  };
  for (Staged& s : staged_) {
    const std::string p = s.path.string();
    std::error_code ec;
    if (fs::is_directory(s.path, ec)) {
      undo();
      throw FileError(p, {}, "is a folder, not a file: give a file name for this output");
    }
    if (s.fd >= 0) {
      // Link the unnamed file in: straight to its name when that is free (no window at all), else
      // under a temporary name that is then renamed over the old file.
      const std::string proc = fmt::format("/proc/self/fd/{}", s.fd);
      if (::linkat(AT_FDCWD, proc.c_str(), AT_FDCWD, s.path.c_str(), AT_SYMLINK_FOLLOW) == 0) {
        placed.push_back(s.path);
        ::close(s.fd);
        s.fd = -1;
        test_pause();
        continue;
      }
      if (errno != EEXIST) {
        const int err = errno;
        undo();
        throw FileError(p, {}, fmt::format("cannot move the written file into place: {}", errno_text(err)));
      }
      s.temporary = temporary_name(s.path);
      if (::linkat(AT_FDCWD, proc.c_str(), AT_FDCWD, s.temporary.c_str(), AT_SYMLINK_FOLLOW) != 0) {
        const int err = errno;
        s.temporary.clear();
        undo();
        throw FileError(p, {}, fmt::format("cannot move the written file into place: {}", errno_text(err)));
      }
      ::close(s.fd);
      s.fd = -1;
      test_pause();
    }
    if (::rename(s.temporary.c_str(), s.path.c_str()) != 0) {
      const int err = errno;
      fs::remove(s.temporary, ec);
      s.temporary.clear();
      undo();
      throw FileError(p, {}, fmt::format("cannot move the written file into place: {}", errno_text(err)));
    }
    s.temporary.clear();
    placed.push_back(s.path);
    test_pause();
  }
  committed_ = true;
  std::vector<fs::path> folders;
  for (const auto& q : placed)
    if (std::find(folders.begin(), folders.end(), folder_of(q)) == folders.end()) folders.push_back(folder_of(q));
  for (const auto& f : folders) sync_folder(f);
  staged_.clear();
}

void write_file_atomically(const fs::path& path, std::string_view bytes, const std::vector<fs::path>& inputs,
                           const WriteOptions& options) {
  OutputSet set(inputs, options);
  set.add(path, bytes);
  set.commit();
}

}  // namespace kinrepair
