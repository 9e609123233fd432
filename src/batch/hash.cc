// XXH3-128 content hashes (batch/hash.h). xxhash is used inline (XXH_INLINE_ALL: the header only, no
// library to link), so the kinrepair library gains no link dependency for it.
#include "kinrepair/batch/hash.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

#include <fmt/format.h>

#define XXH_INLINE_ALL
#include <xxhash.h>

#include "kinrepair/core/error.h"

namespace kinrepair {
namespace {

std::string to_hex(XXH128_hash_t h) { return fmt::format("{:016x}{:016x}", h.high64, h.low64); }

XXH3_state_t* state(void* p) { return static_cast<XXH3_state_t*>(p); }

// Feeds a file's bytes to `update` in blocks.
template <class Update>
void read_blocks(const std::filesystem::path& path, Update update) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw FileError(path.string(), FileLocation(), std::string("cannot open: ") + std::strerror(errno));
  std::string block(1 << 20, '\0');
  for (;;) {
    const std::size_t n = std::fread(block.data(), 1, block.size(), f.get());
    if (n > 0) update(block.data(), n);
    if (n < block.size()) {
      if (std::ferror(f.get())) throw FileError(path.string(), FileLocation(), "cannot read");
      break;
    }
  }
}

}  // namespace

ContentHash::ContentHash() : state_(XXH3_createState()) {
  if (state_ == nullptr) throw std::bad_alloc();
  XXH3_128bits_reset(state(state_));
}

ContentHash::~ContentHash() { XXH3_freeState(state(state_)); }

void ContentHash::add(std::string_view bytes) {
  const std::uint64_t size = bytes.size();
  XXH3_128bits_update(state(state_), &size, sizeof size);
  XXH3_128bits_update(state(state_), bytes.data(), bytes.size());
}

void ContentHash::add_file(const std::filesystem::path& path) {
  // The file's own hash stands for its bytes: the same length-prefixed framing as add().
  add(hash_file(path));
}

std::string ContentHash::hex() const { return to_hex(XXH3_128bits_digest(state(state_))); }

std::string hash_file(const std::filesystem::path& path) {
  std::unique_ptr<XXH3_state_t, XXH_errorcode (*)(XXH3_state_t*)> s(XXH3_createState(), &XXH3_freeState);
  if (!s) throw std::bad_alloc();
  XXH3_128bits_reset(s.get());
  read_blocks(path, [&](const char* data, std::size_t n) { XXH3_128bits_update(s.get(), data, n); });
  return to_hex(XXH3_128bits_digest(s.get()));
}

std::string hash_bytes(std::string_view bytes) { return to_hex(XXH3_128bits(bytes.data(), bytes.size())); }

}  // namespace kinrepair
