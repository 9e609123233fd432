// libFuzzer target: ASF parser on arbitrary bytes, then FK of the rest pose and the BVH writer.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "kinrepair/core/error.h"
#include "kinrepair/io/asf_amc.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/skeleton/forward_kinematics.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    kinrepair::Diagnostics diag;
    const kinrepair::AsfSkeleton asf = kinrepair::parse_asf(text, "fuzz.asf", &diag);
    const kinrepair::Skeleton& s = asf.skeleton;
    kinrepair::Motion rest(1, s.num_channels(), 1.0 / 120);
    std::vector<kinrepair::RigidTransform> g(static_cast<std::size_t>(s.num_joints()));
    kinrepair::forward_kinematics(s, rest.frame(0), g.data());
    const std::string out = kinrepair::format_bvh(s, rest);
    kinrepair::parse_bvh(out, "fuzz-out.bvh");
  } catch (const kinrepair::Error&) {
  }
  return 0;
}
