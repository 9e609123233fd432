// libFuzzer target: BVH parser on arbitrary bytes, then FK and the writer on what it accepts.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "kinrepair/core/error.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/skeleton/forward_kinematics.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    kinrepair::Diagnostics diag;
    kinrepair::BvhReadOptions options;
    options.allow_truncated = (size & 1) != 0;
    const kinrepair::BvhFile f = kinrepair::parse_bvh(text, "fuzz.bvh", options, &diag);
    // Exercise FK and the writer on small results only (the fuzzer wants speed).
    if (f.motion.num_frames > 0 && f.skeleton.num_joints() < 200) {
      std::vector<kinrepair::RigidTransform> g(static_cast<std::size_t>(f.skeleton.num_joints()));
      kinrepair::forward_kinematics(f.skeleton, f.motion.frame(0), g.data());
    }
    if (f.motion.values.size() < 10000) {
      const std::string out = kinrepair::format_bvh(f.skeleton, f.motion);
      kinrepair::parse_bvh(out, "fuzz-out.bvh");
    }
  } catch (const kinrepair::Error&) {
  }
  return 0;
}
