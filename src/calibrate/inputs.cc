// Readers for calibration and solving inputs (see calibrate/inputs.h).
#include "kinrepair/calibrate/inputs.h"

#include "kinrepair/io/asf_amc.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/io/file_info.h"
#include "kinrepair/io/point_roles.h"
#include "kinrepair/io/trc.h"

namespace kinrepair {

MarkerTake read_marker_take(const std::filesystem::path& path, Diagnostics* diagnostics) {
  return read_marker_take(path, TakePoints::kAll, diagnostics);
}

namespace {

MarkerTake select_roles(const MarkerTake& take, const std::vector<PointRole>& roles, TakePoints points) {
  if (points == TakePoints::kAll) return take;
  std::vector<int> columns;
  for (std::size_t k = 0; k < roles.size(); ++k)
    if (roles[k] == PointRole::kMarker || (points == TakePoints::kLabelled && roles[k] == PointRole::kNeverValid))
      columns.push_back(static_cast<int>(k));
  return select_columns(take, columns);
}

}  // namespace

MarkerTake read_marker_take(const std::filesystem::path& path, TakePoints points, Diagnostics* diagnostics) {
  switch (detect_format(path)) {
    case FileFormat::kC3d: {
      const c3d::C3dFile file = c3d::read(path, diagnostics);
      return select_roles(c3d::to_marker_take(file, {}, diagnostics), classify_points(file), points);
    }
    case FileFormat::kTrc: {
      MarkerTake take = trc::read(path, diagnostics).take;
      return select_roles(take, classify_points(take), points);
    }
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
