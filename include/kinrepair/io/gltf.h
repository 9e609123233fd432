// glTF 2.0 export of a skeleton animation (a solve), as one binary .glb file.
//
// What the file holds (docs/skeleton.md, "glTF"):
//   - a node per joint, in the joint hierarchy, named as the joints: its translation is the joint's
//     offset (plus its translation channels), its rotation pre_rotation * channels * post_rotation,
//     so that each node's world transform is the joint's global transform of forward kinematics;
//   - one animation ("take"), a key per frame (LINEAR), of every joint's rotation and of the
//     translation of joints with translation channels (the root);
//   - a stick figure skinned to the joints (one thin bone shape from each joint to each child and
//     end site), so that viewers show the skeleton and Blender imports an armature;
//   - optionally the markers as animated nodes under "markers", each with a small shape; a marker
//     not seen at a frame is scaled to zero there (STEP keys).
// Units are metres, as glTF requires: skeleton lengths are multiplied by `placement.scale`. The
// skeleton is placed in the lab by `placement` (a subject's lab transform); the lab's up axis is
// turned into glTF's +Y by the top node "kinrepair" (for a Z-up lab, (x, y, z) -> (x, z, -y)), which
// Blender's importer turns back, so that in Blender the lab axes are the take's own.
//
// The container is written by tinygltf (Debian's libtinygltf-dev); what is built here is the scene.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "kinrepair/core/marker_take.h"
#include "kinrepair/skeleton/skeleton.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

struct GltfWriteOptions {
  // Skeleton space -> lab (metres): a subject's `lab`; for a skeleton file of its own (BVH, ASF),
  // scale = metres per skeleton unit and no rotation or translation.
  LabTransform placement;
  // The lab's up axis, 0, 1 or 2 for +x, +y, +z: 2 for a marker lab (C3D and TRC takes are Z-up,
  // as the solver assumes), 1 for BVH and ASF skeletons (Y-up by convention).
  int up_axis = 2;
  // The skinned stick figure (false: joint nodes only, which many viewers show as nothing).
  bool stick_figure = true;
  // Name of the scene and the animation.
  std::string name = "take";
};

// The options for a solve of `subject` shown in its lab: placement = subject.lab, a Z-up lab.
GltfWriteOptions gltf_options_in_lab(const Subject& subject, std::string name = "take");

// Returns the bytes of a .glb file of `skeleton` animated by `motion` and, when `markers` is given,
// its markers (lab metres, labels as node names, frames at the motion's rate; the take must have
// as many frames as the motion). Throws kinrepair::Error when the motion does not fit the skeleton,
// the motion has no frames or no frame time, the placement or up axis is invalid, or a value is not
// finite.
std::string format_glb(const Skeleton& skeleton, const Motion& motion, const GltfWriteOptions& options = {},
                       const MarkerTake* markers = nullptr);

// format_glb + write_file_atomically (never over one of `inputs`; FileError on failure).
void write_glb(const std::filesystem::path& path, const Skeleton& skeleton, const Motion& motion,
               const GltfWriteOptions& options = {}, const MarkerTake* markers = nullptr,
               const std::vector<std::filesystem::path>& inputs = {});

// The rotation that turns the lab's +up_axis into glTF's +Y (a proper rotation; identity for 1).
// Throws kinrepair::Error for an axis other than 0, 1, 2.
Eigen::Matrix3d gltf_up_rotation(int up_axis);

}  // namespace kinrepair
