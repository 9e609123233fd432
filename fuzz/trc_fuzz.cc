// libFuzzer target for the TRC reader: any bytes must parse or throw kinrepair::Error, and what
// parses must serialize and parse again to the same take.
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "kinrepair/core/error.h"
#include "kinrepair/io/trc.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  kinrepair::trc::TrcFile file;
  try {
    kinrepair::Diagnostics diagnostics;
    file = kinrepair::trc::parse(text, "fuzz.trc", &diagnostics);
  } catch (const kinrepair::Error&) {
    return 0;
  }
  // A file we read must be writable and read back identically (the writer's own output).
  const std::string again = kinrepair::trc::serialize(file);
  const kinrepair::trc::TrcFile back = kinrepair::trc::parse(again, "fuzz-roundtrip.trc", nullptr);
  const kinrepair::MarkerTake& a = file.take;
  const kinrepair::MarkerTake& b = back.take;
  if (a.num_frames() != b.num_frames() || a.num_markers() != b.num_markers() || a.labels != b.labels ||
      a.valid_mask() != b.valid_mask() || a.rate != b.rate || a.first_frame != b.first_frame ||
      file.frame_numbers != back.frame_numbers || file.times != back.times) {
    std::abort();
  }
  for (std::size_t i = 0; i < a.positions().size(); ++i) {
    if (!a.valid_mask()[i]) continue;
    const double scale = 1.0 + a.positions()[i].cwiseAbs().maxCoeff();
    if ((a.positions()[i] - b.positions()[i]).cwiseAbs().maxCoeff() > 1e-10 * scale) std::abort();
  }
  return 0;
}
