// The neural solver's geometry (Holden 2018, algorithms.md §4): the per-frame local reference frame F
// from the torso markers, the network's input and output layout.
//
// Frame F: the rigid transform (rotation + translation, metres) that best maps the model's mean torso
// layout onto the valid torso markers of a frame (Kabsch / orthogonal Procrustes):
//   F = argmin sum_k |F(layout_k) - x_k|^2  over the valid torso markers k (at least 3, not collinear).
// Everything the network sees and says is in F: a lab point x becomes F^-1(x).
//
// Input vector of one frame (num_markers m, in model marker order), 6 m floats:
//   [0, 3m)   markers in F, metres, (x, y, z) per marker; occluded (invalid) markers are 0
//   [3m, 6m)  pre-weighted offsets Z^_m = sum_i w_mi Z_mi in metres (each Z_mi in its joint's frame)
// Output vector of one frame (num_joints j, in model joint order), 12 j floats:
//   per joint the global transform in F: rotation row-major (9), then translation in metres (3).
// Both are normalised by the model's mean/std before / after the network (model.h).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "kinrepair/core/rigid_fit.h"
#include "kinrepair/skeleton/transform.h"

namespace kinrepair {

inline constexpr int kNeuralFloatsPerJoint = 12;

// Kabsch fit (fit_rigid of core/rigid_fit.h) of `layout` (points a_k) onto `observed` (points b_k) over
// the k with valid[k] != 0: F with F(a_k) ~ b_k. Returns false (F untouched) with fewer than 3 valid
// points or a degenerate (collinear) set. nearest_rotation is core/rigid_fit.h's.
bool fit_rigid_frame(const Eigen::Vector3d* layout, const Eigen::Vector3d* observed, const std::uint8_t* valid,
                     int count, RigidTransform& frame);

// One output block (12 floats, see the file comment) <-> a transform.
void transform_to_floats(const RigidTransform& t, float* out12);
RigidTransform floats_to_transform(const float* in12);  // rotation as stored (not re-orthogonalised)

}  // namespace kinrepair
