// libFuzzer target for subject files: any bytes must load or throw kinrepair::FileError naming the
// file (never a JSON library exception, never a subject outside subject_limits), and what loads must
// write and load again to the same JSON.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "kinrepair/core/error.h"
#include "kinrepair/subject/subject.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  kinrepair::Subject subject;
  try {
    subject = kinrepair::parse_subject(text, "fuzz.json");
  } catch (const kinrepair::FileError& e) {
    if (e.path() != "fuzz.json") std::abort();
    return 0;
  }
  if (kinrepair::find_subject_range_problem(subject)) std::abort();
  const std::string again = kinrepair::subject_file_text(subject);
  const kinrepair::Subject back = kinrepair::parse_subject(again, "fuzz-roundtrip.json");
  if (kinrepair::subject_file_text(back) != again) std::abort();
  return 0;
}
