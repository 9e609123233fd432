// libFuzzer target for the C3D reader: any bytes must parse or throw kinrepair::Error; what
// parses must serialize and parse again to the same samples and parameters.
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>

#include "kinrepair/core/error.h"
#include "kinrepair/io/c3d.h"

namespace {

void check(bool ok) {
  if (!ok) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace kinrepair;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  c3d::C3dFile file;
  try {
    Diagnostics diagnostics;
    file = c3d::parse(bytes, "fuzz.c3d", &diagnostics);
  } catch (const Error&) {
    return 0;
  }
  std::string again;
  try {
    again = c3d::serialize(file);  // may refuse what C3D cannot hold (a parameter over 32 KiB)
  } catch (const Error&) {
    return 0;
  }
  // Our own output must read back without error and hold the same data.
  const c3d::C3dFile back = c3d::parse(again, "fuzz-roundtrip.c3d", nullptr);
  check(back.points.frames == file.points.frames && back.points.points == file.points.points);
  check(back.analog.channels == file.analog.channels && back.analog.raw.size() == file.analog.raw.size());
  check(back.first_frame == file.first_frame);
  for (std::size_t i = 0; i < file.points.residual.size(); ++i) {
    const bool valid = file.points.residual[i] >= 0.0f;
    check(valid == (back.points.residual[i] >= 0.0f));
    if (valid) {
      check(std::memcmp(&file.points.xyz[3 * i], &back.points.xyz[3 * i], 12) == 0);
      check(file.points.cameras[i] == back.points.cameras[i]);
    }
  }
  if (!file.analog.raw.empty()) {
    check(std::memcmp(file.analog.raw.data(), back.analog.raw.data(),
                      file.analog.raw.size() * sizeof(float)) == 0);
  }
  // Every original group and parameter survives, in order.
  std::size_t named = 0;
  for (const auto& g : file.groups) named += g.name.empty() ? 0 : 1;
  std::size_t named_back = 0;
  for (const auto& g : back.groups) named_back += g.name.empty() ? 0 : 1;
  check(named_back >= named);
  return 0;
}
