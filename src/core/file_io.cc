#include "kinrepair/core/file_io.h"

#include <cerrno>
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

void write_file_atomically(const std::filesystem::path& path, std::string_view bytes,
                           const std::vector<std::filesystem::path>& inputs, const WriteOptions& options) {
  std::error_code ec;
  if (!options.allow_overwrite_input) {
    for (const auto& input : inputs) {
      if (std::filesystem::exists(path, ec) && std::filesystem::equivalent(path, input, ec)) {
        throw FileError(path.string(), {}, "refusing to overwrite the input file (choose another output path)");
      }
    }
  }
  const auto dir = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  std::random_device rd;
  const auto tmp = dir / fmt::format(".{}.tmp{:08x}", path.filename().string(), rd());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
  if (fd < 0) throw FileError(path.string(), {}, fmt::format("cannot create {}: {}", tmp.string(), std::strerror(errno)));
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t w = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (w < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      std::filesystem::remove(tmp, ec);
      throw FileError(path.string(), {}, fmt::format("write failed: {}", std::strerror(err)));
    }
    written += static_cast<std::size_t>(w);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    std::filesystem::remove(tmp, ec);
    throw FileError(path.string(), {}, "cannot flush the written file");
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw FileError(path.string(), {}, fmt::format("cannot rename into place: {}", ec.message()));
  }
}

}  // namespace kinrepair
