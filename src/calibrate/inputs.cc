// Readers for calibration and solving inputs (see calibrate/inputs.h).
#include "kinrepair/calibrate/inputs.h"

#include "kinrepair/io/asf_amc.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/io/file_info.h"
#include "kinrepair/io/trc.h"

namespace kinrepair {

MarkerTake read_marker_take(const std::filesystem::path& path, Diagnostics* diagnostics) {
  switch (detect_format(path)) {
    case FileFormat::kC3d:
      return c3d::to_marker_take(c3d::read(path, diagnostics), {}, diagnostics);
    case FileFormat::kTrc:
      return trc::read(path, diagnostics).take;
    default:
      throw Error(path.string() + ": not a marker file (expected .c3d or .trc)");
  }
}

SkeletonMotion read_skeleton_motion(const std::filesystem::path& motion_path,
                                    const std::filesystem::path& skeleton_path, double bvh_metres_per_unit,
                                    Diagnostics* diagnostics) {
  const FileFormat format = detect_format(motion_path);
  if (format == FileFormat::kAmc) {
    if (skeleton_path.empty()) throw Error(motion_path.string() + ": an AMC motion needs its ASF skeleton");
    const AsfSkeleton asf = read_asf(skeleton_path, diagnostics);
    AmcFile amc = read_amc(motion_path, asf, {}, diagnostics);
    return {asf.skeleton, std::move(amc.motion)};
  }
  if (format == FileFormat::kBvh) {
    if (!skeleton_path.empty())
      throw Error(motion_path.string() + ": a BVH motion holds its own skeleton; give no separate skeleton");
    BvhReadOptions options;
    options.metres_per_unit = bvh_metres_per_unit;
    BvhFile bvh = read_bvh(motion_path, options, diagnostics);
    return {std::move(bvh.skeleton), std::move(bvh.motion)};
  }
  throw Error(motion_path.string() + ": not a skeleton motion (expected .amc with an .asf, or .bvh)");
}

}  // namespace kinrepair
