// libFuzzer target for decisions files (repair/decisions.h): any bytes must load or throw
// kinrepair::FileError naming the file (never a JSON library exception), what loads must pass
// RepairOptions::validate, and must write and load again to the same text.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "kinrepair/core/error.h"
#include "kinrepair/repair/decisions.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  kinrepair::DecisionsFile file;
  try {
    file = kinrepair::parse_decisions(text, "fuzz.json");
  } catch (const kinrepair::FileError& e) {
    if (e.path() != "fuzz.json") std::abort();
    return 0;
  }
  kinrepair::RepairOptions options;
  options.decisions = file.decisions;
  try {
    options.validate();
  } catch (const kinrepair::Error&) {
    std::abort();
  }
  const std::string again = kinrepair::format_decisions(file);
  if (kinrepair::format_decisions(kinrepair::parse_decisions(again, "fuzz-roundtrip.json")) != again) std::abort();
  return 0;
}
