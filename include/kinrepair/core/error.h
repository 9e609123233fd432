// Errors and warnings at the file and user boundaries.
//
// Every parser throws kinrepair::FileError for input it cannot read: the message names the
// file, the place (byte offset, line or frame) and what was expected, in one line, so that
// the CLI can print it as it is. Recoverable oddities go to a Diagnostics list instead.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace kinrepair {

// Base class of every error kinrepair throws on bad input or bad usage.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Where in a file something was found: a byte offset (binary formats) or a line (text formats).
struct FileLocation {
  enum class Kind { kNone, kByte, kLine, kFrame } kind = Kind::kNone;
  std::int64_t value = 0;

  static FileLocation byte(std::int64_t offset) { return {Kind::kByte, offset}; }
  static FileLocation line(std::int64_t number) { return {Kind::kLine, number}; }
  static FileLocation frame(std::int64_t number) { return {Kind::kFrame, number}; }
  // "byte 512", "line 7", "frame 12" or "" for kNone.
  std::string to_string() const;
};

// A file that cannot be read (or written). what() is "<path>: <location>: <message>".
class FileError : public Error {
 public:
  FileError(std::string path, FileLocation where, const std::string& message);
  const std::string& path() const { return path_; }
  const FileLocation& where() const { return where_; }
  const std::string& message() const { return message_; }

 private:
  std::string path_;
  FileLocation where_;
  std::string message_;
};

// What a warning is about, where a caller decides on it (the repair refuses a truncated take).
enum class WarningKind { kOther, kTruncated };

// Something odd that was worked around while reading; the reader carried on.
struct Warning {
  FileLocation where;
  std::string message;
  WarningKind kind = WarningKind::kOther;
};

// Collected warnings of one read or write. Readers append; callers print or store them.
struct Diagnostics {
  std::vector<Warning> warnings;
  void warn(FileLocation where, std::string message, WarningKind kind = WarningKind::kOther) {
    warnings.push_back({where, std::move(message), kind});
  }
  bool empty() const { return warnings.empty(); }
  // Whether the file was cut short (data read up to where it ends: fewer frames than it declares).
  bool truncated() const {
    for (const Warning& w : warnings)
      if (w.kind == WarningKind::kTruncated) return true;
    return false;
  }
};

}  // namespace kinrepair
