// File-to-file conversion between the supported formats: the engine of `kinrepair convert`.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "kinrepair/core/error.h"
#include "kinrepair/skeleton/skeleton.h"

namespace kinrepair {

struct ConvertOptions {
  std::filesystem::path skeleton;  // the ASF an AMC input needs
  // Metres per unit of a BVH input, for a .glb output (glTF is in metres; BVH does not say its unit).
  // 0: guessed from the skeleton's size (bvh_unit_guess), and the guess is reported in `notes`.
  double bvh_metres_per_unit = 0.0;
};

// The unit of a BVH skeleton guessed from its size: of metres, centimetres, millimetres, inches and the
// CMU ASF unit (0.0254 / 0.45 m), the one that makes the rest pose's largest extent (joints and end
// sites) closest to 1.7 m, a person's height. `name` says which ("centimetres").
struct BvhUnitGuess {
  double metres_per_unit = 0.0;
  std::string name;
  double extent_units = 0.0;  // the rest pose's largest extent, in file units
};
BvhUnitGuess bvh_unit_guess(const Skeleton& skeleton);

struct ConvertReport {
  std::string from, to;                // format names
  std::vector<std::string> not_kept;   // what the target format cannot hold, in plain words
  std::vector<std::string> notes;      // what the conversion assumed (a BVH's unit), in plain words
  Diagnostics diagnostics;             // warnings of the read
};

// Converts `input` to `output`, formats taken from the file names (see detect_format):
// C3D->C3D (rewritten as Intel float), C3D<->TRC, TRC->TRC, AMC+ASF->BVH, BVH->BVH, ASF->BVH
// (the rest pose as one frame), and BVH, AMC+ASF and ASF to glTF binary (.glb, kinrepair/io/gltf.h:
// the skeleton as nodes with its animation and a stick figure; Y-up, as BVH and ASF are by
// convention). Writes atomically and never over the input. Throws
// kinrepair::Error for a pair it cannot convert (markers to a skeleton motion and back need
// a solve) and FileError for unreadable input.
ConvertReport convert_file(const std::filesystem::path& input, const std::filesystem::path& output,
                           const ConvertOptions& options = {});

}  // namespace kinrepair
