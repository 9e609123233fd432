// Reading the inputs of calibration and solving: a marker take and a skeleton motion, any format.
#pragma once

#include <filesystem>

#include "kinrepair/core/error.h"
#include "kinrepair/core/marker_take.h"
#include "kinrepair/skeleton/skeleton.h"

namespace kinrepair {

// A C3D or TRC file (by detect_format) as a MarkerTake in metres. Throws FileError for unreadable
// files and kinrepair::Error for other formats; warnings of the read go to `diagnostics`.
MarkerTake read_marker_take(const std::filesystem::path& path, Diagnostics* diagnostics = nullptr);

// Which points a take read for the algorithms holds.
enum class TakePoints {
  kAll,      // every point of the file, in file order
  kMarkers,  // the markers only (io/point_roles.h), MarkerTake::source_points naming each column's point
  kLabelled, // the markers and the never-valid points (calibration names never-seen markers itself)
};
// As above, with every point or the markers only.
MarkerTake read_marker_take(const std::filesystem::path& path, TakePoints points, Diagnostics* diagnostics = nullptr);

struct SkeletonMotion {
  Skeleton skeleton;
  Motion motion;
};

// An AMC with its ASF skeleton (`skeleton_path` required), or a BVH (`skeleton_path` must be empty;
// its length unit is unknown to the file: bvh_metres_per_unit, 0 = unknown). Throws FileError for
// unreadable files and kinrepair::Error for a missing or superfluous skeleton or another format.
SkeletonMotion read_skeleton_motion(const std::filesystem::path& motion_path,
                                    const std::filesystem::path& skeleton_path, double bvh_metres_per_unit = 0.0,
                                    Diagnostics* diagnostics = nullptr);

}  // namespace kinrepair
