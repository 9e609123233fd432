// BVH (Biovision Hierarchy) reader and writer.
//
// Reading: any channel subset and order per joint (orders change from joint to joint in real
// files), position channels on any joint, End Site, CRLF / tabs / blank lines, "Frames:" and
// "Frame Time:". Rotations come out in radians, positions in the file's units. BVH files do not
// state their length unit: the caller may pass it (BvhReadOptions::metres_per_unit).
//
// Writing: standard layout (HIERARCHY / ROOT / JOINT / End Site / MOTION / Frames: / Frame Time:,
// tab indentation, OFFSET before CHANNELS, one frame per line) as Blender and three.js read it.
// Joints with pre/post rotations (ASF bones) cannot be expressed as such in BVH: their rotations
// are re-expressed as Euler angles (see format_bvh) so that FK of the written file equals FK of
// the source skeleton.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "kinrepair/core/error.h"
#include "kinrepair/skeleton/euler.h"
#include "kinrepair/skeleton/skeleton.h"

namespace kinrepair {

struct BvhReadOptions {
  // Metres per file unit, when the caller knows it (0 = unknown); stored in the Skeleton.
  double metres_per_unit = 0.0;
  // A file that ends before the frame count it declares (or in the middle of a frame line):
  // true keeps the complete frames and adds a warning; false throws FileError.
  bool allow_truncated = true;
};

struct BvhFile {
  Skeleton skeleton;  // joints in file order; pre/post rotations are identity
  Motion motion;      // rotations in radians, positions in file units
};

// Parses BVH text held in memory. `path` only names the source in error messages.
// Throws FileError(path, line N, what was expected) for anything it cannot read: bad keywords,
// missing braces, unknown channel names, bad numbers, a frame line with the wrong number of
// values, a declared frame count that the file cannot hold (see allow_truncated), more than one
// ROOT. Extra frame lines after the declared count are ignored with a warning.
BvhFile parse_bvh(std::string_view text, const std::string& path, const BvhReadOptions& options = {},
                  Diagnostics* diagnostics = nullptr);

// Reads and parses a BVH file (read_file + parse_bvh); same errors.
BvhFile read_bvh(const std::filesystem::path& path, const BvhReadOptions& options = {},
                 Diagnostics* diagnostics = nullptr);

struct BvhWriteOptions {
  // Multiplies every length written (offsets, position channels, end sites): e.g.
  // skeleton.metres_per_unit() / 0.01 writes centimetres.
  double scale = 1.0;
  // Significant digits of every number; 0 writes the shortest text that reads back to the exact
  // same double. 12 keeps round trips far inside 1e-9 relative and files readable.
  int precision = 12;
  // Joints without channels get "CHANNELS 3 <pad_order> rotations" with zero values: some
  // importers mishandle a JOINT without channels. false writes "CHANNELS 0".
  bool pad_empty_joints = true;
  EulerOrder pad_order = {Axis::kZ, Axis::kX, Axis::kY};
  // Every joint with a rotation channel gets exactly three distinct rotation channels: Blender's
  // importer takes only 0 or 3 per joint (KeyError otherwise). A joint with 1 or 2 rotation axes
  // gets the missing axes, written as 0 in every frame, in pad_order when its own axes keep their
  // order there, else after its own axes (the rotation product is unchanged, so FK is exact); a
  // joint with a repeated rotation axis is re-expressed in default_order. Translation channels
  // are unchanged. false writes such joints' channels as they are.
  bool pad_rotations = true;
  // Channel order for joints whose rotations are re-expressed and whose own rotation channels are
  // not three distinct axes (e.g. a 1-dof ASF knee with a bone axis).
  EulerOrder default_order = {Axis::kZ, Axis::kY, Axis::kX};
};

// Formats a skeleton and motion as BVH text. Joints with identity pre/post rotation (and such
// parents) keep their channels exactly, but for the zero rotations of pad_rotations. Any other joint j is written in a frame F_j = G_j * Q_j,
// with Q_j constant and chosen so that its rest rotation is the identity: its offset and position
// channels are rotated by Q_parent^T, its rotation becomes A * R * A^T (A = Q_parent^T * pre) as
// three Euler angles (its own order if it has three distinct rotation axes, else default_order),
// decomposed frame to frame near the previous angles so that curves stay continuous. Global joint
// positions are unchanged; for ASF skeletons Q_j is the identity, so global orientations are too.
// Throws kinrepair::Error when motion and skeleton sizes disagree or an option is invalid.
std::string format_bvh(const Skeleton& skeleton, const Motion& motion, const BvhWriteOptions& options = {});

// format_bvh + write_file_atomically (refuses to overwrite any of `inputs`; FileError on failure).
void write_bvh(const std::filesystem::path& path, const Skeleton& skeleton, const Motion& motion,
               const BvhWriteOptions& options = {}, const std::vector<std::filesystem::path>& inputs = {});

}  // namespace kinrepair
