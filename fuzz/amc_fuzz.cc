// libFuzzer target: AMC parser on arbitrary bytes against a fixed small ASF (root + 3 bones with
// 3, 1, 2 rotation dofs and a translation dof), then the BVH writer on what it accepts.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "kinrepair/core/error.h"
#include "kinrepair/io/asf_amc.h"
#include "kinrepair/io/bvh.h"

namespace {

const char* const kAsf =
    ":version 1.10\n:name FUZZ\n:units\n  mass 1.0\n  length 0.45\n  angle deg\n"
    ":root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n"
    ":bonedata\n"
    "  begin\n    id 1\n    name femur\n    direction 0 -1 0\n    length 7\n    axis 0 0 20 XYZ\n"
    "    dof rx ry rz\n    limits (-160 20)\n    (-70 70)\n    (-60 70)\n  end\n"
    "  begin\n    id 2\n    name tibia\n    direction 0 -1 0\n    length 7\n    axis 0 0 20 XYZ\n"
    "    dof rx\n    limits (-10 170)\n  end\n"
    "  begin\n    id 3\n    name foot\n    direction 0 0 1\n    length 2\n    axis -90 0 20 XYZ\n"
    "    dof tx rx rz\n  end\n"
    ":hierarchy\n  begin\n    root femur\n    femur tibia\n    tibia foot\n  end\n";

const kinrepair::AsfSkeleton& skeleton() {
  static const kinrepair::AsfSkeleton asf = kinrepair::parse_asf(kAsf, "fuzz-fixed.asf");
  return asf;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    kinrepair::Diagnostics diag;
    kinrepair::AmcReadOptions options;
    options.allow_truncated = (size & 1) != 0;
    const kinrepair::AmcFile amc = kinrepair::parse_amc(text, "fuzz.amc", skeleton(), options, &diag);
    if (amc.motion.num_frames < 500) {
      const std::string out = kinrepair::format_bvh(skeleton().skeleton, amc.motion);
      kinrepair::parse_bvh(out, "fuzz-out.bvh");
    }
  } catch (const kinrepair::Error&) {
  }
  return 0;
}
