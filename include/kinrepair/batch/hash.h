// Content hashes of a batch's inputs, settings and outputs (XXH3 128-bit, libxxhash): a take is done
// when the hash of what made it and of what it wrote are those its record holds.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace kinrepair {

// A running XXH3-128 hash. Each add() hashes its length as well as its bytes, so the parts of a key
// cannot run into each other ("ab" + "c" differs from "a" + "bc").
class ContentHash {
 public:
  ContentHash();
  ~ContentHash();
  ContentHash(const ContentHash&) = delete;
  ContentHash& operator=(const ContentHash&) = delete;
  void add(std::string_view bytes);
  // The file's bytes (read in blocks); throws FileError naming the path when it cannot be read.
  void add_file(const std::filesystem::path& path);
  // 32 lower-case hex digits.
  std::string hex() const;

 private:
  void* state_;  // XXH3_state_t
};

// The XXH3-128 of a file's bytes alone (as `xxhsum -H2` prints it), 32 hex digits. Throws FileError.
std::string hash_file(const std::filesystem::path& path);
// The same of bytes in memory.
std::string hash_bytes(std::string_view bytes);

}  // namespace kinrepair
