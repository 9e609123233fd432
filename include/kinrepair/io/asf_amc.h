// Acclaim ASF (skeleton) / AMC (motion) reader, and AMC -> BVH conversion.
//
// Mapping to the Skeleton model (verified against a third-party BVH conversion and the C3D
// markers of the same takes; see docs/skeleton.md):
//  - joint 0 is the root; every ASF bone becomes a joint at its proximal end, in depth-first
//    order of :hierarchy (children in listed order);
//  - a bone's offset from its parent joint is the parent bone's direction * length (root
//    children: 0; the root's offset is :root position); a leaf bone's end site is its own
//    direction * length. Offsets are world-frame vectors because every joint frame is
//    world-aligned at rest;
//  - `axis ax ay az ORDER` gives the bone frame C = product of the three axis rotations applied
//    in ORDER (for XYZ: C = Rz(az) * Ry(ay) * Rx(ax)); the joint gets pre = C, post = C^T;
//  - the dof rotations are applied in the order listed ("dof rx ry rz": M = Rz * Ry * Rx), so the
//    joint's rotation channels are the listed rotation dofs in REVERSE order (the model composes
//    left to right); translation dofs come first. amc_channels tells where each AMC value goes;
//  - lengths stay in ASF units; metres_per_unit = 0.0254 / (:units length) (CMU/Vicon convention:
//    file value / length = inches). Angles become radians; limits follow their channels.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "kinrepair/core/error.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/skeleton/skeleton.h"

namespace kinrepair {

struct AsfSkeleton {
  Skeleton skeleton;
  std::string version;        // :version
  std::string name;           // :name
  std::string documentation;  // :documentation lines joined with '\n'
  double mass_unit = 1.0;     // :units mass
  double length_unit = 1.0;   // :units length (file value / length_unit = inches)
  bool degrees = true;        // :units angle
  // Per joint: the frame-vector index of each value an AMC line lists for that joint, in ASF
  // dof order (root: `order`).
  std::vector<std::vector<int>> amc_channels;
  // The ASF `id` of each joint's bone (root: 0; -1 when the bone had none).
  std::vector<int> bone_ids;
};

// Parses ASF text held in memory; `path` only names the source in errors.
// Throws FileError(path, line N, what was expected) for: unknown or malformed keywords inside a
// bone, bad numbers, a direction or axis without 3 values, an axis order that is not three of X/Y/Z,
// unknown dof names, the bone-stretch dof "l" (not supported), a limits count that does not
// match the dof count, duplicate bone names, hierarchy lines naming unknown bones, a bone listed
// twice or not reachable from the root, a missing :root / :bonedata / :hierarchy, truncation
// inside a block. Unknown sections and bone keywords that kinrepair ignores go to diagnostics.
AsfSkeleton parse_asf(std::string_view text, const std::string& path, Diagnostics* diagnostics = nullptr);
// read_file + parse_asf.
AsfSkeleton read_asf(const std::filesystem::path& path, Diagnostics* diagnostics = nullptr);

struct AmcReadOptions {
  // AMC files do not state their rate; CMU and HDM05 record at 120 Hz.
  double frame_time = 1.0 / 120.0;
  // A last frame cut off by the end of the file (real: CMU 07_12-walk.amc): true drops it with a
  // warning, false throws FileError. An incomplete frame followed by another frame always throws.
  bool allow_truncated = true;
};

struct AmcFile {
  Motion motion;        // channels as in AsfSkeleton::skeleton, radians / ASF length units
  int first_frame = 1;  // number of the first frame as written in the file
};

// Parses AMC text against its skeleton. Frames are "N" lines followed by "bone values..." lines
// in any order; :DEGREES / :RADIANS (default: the ASF angle unit), :FULLY-SPECIFIED, '#' comments
// and CRLF are accepted. Throws FileError(path, line N, ...) for an unknown bone, a bone given
// twice in a frame, a wrong number of values for a bone, a bad number, data before the first
// frame number, a frame missing a bone that has dofs. Frame numbers that do not count up by one
// give a warning.
AmcFile parse_amc(std::string_view text, const std::string& path, const AsfSkeleton& asf,
                  const AmcReadOptions& options = {}, Diagnostics* diagnostics = nullptr);
AmcFile read_amc(const std::filesystem::path& path, const AsfSkeleton& asf,
                 const AmcReadOptions& options = {}, Diagnostics* diagnostics = nullptr);

struct AmcToBvhOptions {
  AmcReadOptions amc;
  // Length unit of the BVH: metres per written unit; 0 keeps the ASF units (as CMU's own BVH
  // conversions do). E.g. 0.01 writes centimetres.
  double output_metres_per_unit = 0.0;
  // Formatting; its scale is replaced by the unit conversion above.
  BvhWriteOptions bvh;
};

// Reads ASF + AMC and writes the equivalent BVH (write_bvh; never over an input). FK of the
// written BVH equals FK of the ASF/AMC (scaled by the unit change). Throws what the readers and
// the writer throw.
void convert_amc_to_bvh(const std::filesystem::path& asf_path, const std::filesystem::path& amc_path,
                        const std::filesystem::path& bvh_path, const AmcToBvhOptions& options = {},
                        Diagnostics* diagnostics = nullptr);

}  // namespace kinrepair
