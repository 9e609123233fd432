// Forward kinematics: channel values -> global joint transforms (see skeleton.h for the model).
//
// All outputs are in skeleton units; multiply by Skeleton::metres_per_unit() for metres.
// The single-frame functions allocate nothing, so a solver can call them millions of times.
#pragma once

#include <vector>

#include "kinrepair/skeleton/skeleton.h"
#include "kinrepair/skeleton/transform.h"

namespace kinrepair {

// Local transform of joint j (relative to its parent) for one frame vector `frame_values`
// (Skeleton::num_channels() values; the joint reads its own slice).
RigidTransform local_transform(const Skeleton& skeleton, int j, const double* frame_values);

// Global transforms of every joint for one frame: out_globals must hold num_joints() entries.
// No allocation; no bounds checks (the caller passes arrays of the right sizes).
void forward_kinematics(const Skeleton& skeleton, const double* frame_values, RigidTransform* out_globals);

// Global transforms for every frame of a motion: frame-major, num_frames * num_joints entries.
// Throws kinrepair::Error when motion.num_channels != skeleton.num_channels() or the value array
// has the wrong size.
std::vector<RigidTransform> forward_kinematics(const Skeleton& skeleton, const Motion& motion);

// Joint origins (global translations) for one frame; out must hold num_joints() entries.
// `scratch` must hold num_joints() transforms (kept by the caller so that nothing is allocated).
void joint_positions(const Skeleton& skeleton, const double* frame_values, RigidTransform* scratch,
                     Eigen::Vector3d* out);

// Joint origins for every frame, frame-major (num_frames * num_joints). Same errors as the
// batch forward_kinematics.
std::vector<Eigen::Vector3d> joint_positions(const Skeleton& skeleton, const Motion& motion);

// Global end-site positions from the global transforms of one frame: one per joint that has an
// end site, in joint order; out must hold num_end_sites() entries.
void end_site_positions(const Skeleton& skeleton, const RigidTransform* globals, Eigen::Vector3d* out);

}  // namespace kinrepair
