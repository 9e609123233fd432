#include "kinrepair/core/error.h"

#include <fmt/format.h>

namespace kinrepair {

std::string FileLocation::to_string() const {
  switch (kind) {
    case Kind::kByte: return fmt::format("byte {}", value);
    case Kind::kLine: return fmt::format("line {}", value);
    case Kind::kFrame: return fmt::format("frame {}", value);
    case Kind::kNone: break;
  }
  return {};
}

namespace {
std::string compose(const std::string& path, const FileLocation& where, const std::string& message) {
  const std::string place = where.to_string();
  return place.empty() ? fmt::format("{}: {}", path, message) : fmt::format("{}: {}: {}", path, place, message);
}
}  // namespace

FileError::FileError(std::string path, FileLocation where, const std::string& message)
    : Error(compose(path, where, message)), path_(std::move(path)), where_(where), message_(message) {}

}  // namespace kinrepair
