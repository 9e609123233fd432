// Point roles: which points of a take are physical markers.
//
// A C3D file's POINT section holds more than markers: processing software stores its model
// outputs there too (joint angles, forces, moments, powers, segment axes, centres of mass), and
// a capture leaves unlabelled trajectories and labels that never saw a sample. Repair, fill,
// solve, corruption, evaluation and calibration work on the markers only and write every other
// point back as it was read. The rules, in this order (the first that applies decides):
//   model-output  the label (exactly, prefix included) is listed by a char parameter of the POINT
//                 group that lists point labels: ANGLES, FORCES, MOMENTS, POWERS, SCALARS,
//                 REACTIONS, or any parameter that POINT:TYPE_GROUPS names; or the label without
//                 its subject prefix is a computed point by name (is_computed_point_label)
//   unlabelled    is_unlabelled_label (empty, "*12", "#", "Unlabeled 3", ...)
//   never-valid   no valid sample in the take (the reader's validity rule, zero-coded gaps included)
//   marker        everything else
// TRC files hold no model lists: their points are markers unless unlabelled or never valid.
// See docs/c3d.md ("Point roles").
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "kinrepair/core/marker_take.h"
#include "kinrepair/io/c3d.h"

namespace kinrepair {

enum class PointRole { kMarker, kModelOutput, kUnlabelled, kNeverValid };
inline constexpr int kNumPointRoles = 4;

// "marker", "model-output", "unlabelled", "never-valid".
std::string_view point_role_name(PointRole role);

// Empty (also after trimming spaces), "*" or "*<digits>" (Vicon Nexus), "Unlabeled <n>" /
// "Unlabelled <n>" (case-insensitive), or no letter or digit at all ("#"). A subject prefix is
// stripped first.
bool is_unlabelled_label(std::string_view label);

// Points that processing software computes, recognised by name (case-insensitive, subject prefix
// stripped): Plug-in Gait's segment axes, a segment code followed by O, A, L or P (origin,
// anterior, lateral, proximal) with the codes PEL, TRX, HED, and L/R + CL, HU, RA, HN, FE, TI, FO,
// TO (clavicle, humerus, radius, hand, femur, tibia, foot, toe), e.g. LFEO, PELP; and names that
// contain "Centre" or "Center" (CentreOfMass, CentreOfMassFloor, LeftHipCenter). No marker of the
// Plug-in Gait, CMU or HDM05 marker sets has such a name.
bool is_computed_point_label(std::string_view label);

// The point labels a file lists as model outputs (the POINT parameters above), as stored.
std::vector<std::string> model_output_labels(const c3d::C3dFile& file);

// One role per point of the file, by the rules above. Labels are file.point_labels() (an empty
// one is unlabelled, although the take calls it "P<n>"); validity follows `options.zero_gaps`
// as c3d::to_marker_take does.
std::vector<PointRole> classify_points(const c3d::C3dFile& file, const c3d::TakeOptions& options = {});

// One role per column of a take from a file without model lists (TRC): unlabelled, never-valid
// or marker.
std::vector<PointRole> classify_points(const MarkerTake& take);

// How many points have each role, indexed by static_cast<int>(role).
std::array<int, kNumPointRoles> count_roles(const std::vector<PointRole>& roles);

// The indices of the points whose role is kMarker, in order.
std::vector<int> marker_points(const std::vector<PointRole>& roles);

// The marker columns of a take from a file without model lists (TRC), by
// classify_points(take): select_columns(take, marker_points(...)), so source_points say where
// each column came from and put_columns puts them back.
MarkerTake marker_columns(const MarkerTake& take);

}  // namespace kinrepair
