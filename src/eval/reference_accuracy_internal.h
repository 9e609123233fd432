// The pieces of load_held_out_clip (eval/reference_accuracy.h); internal: used by
// src/eval/reference_accuracy.cc and its tests.
#pragma once

#include <cstdint>
#include <string_view>

#include "kinrepair/eval/reference_accuracy.h"

namespace kinrepair {

// FNV-1a 64-bit hash of a string: a clip's fixed seed from its file name, so a clip gets the same
// noise and corruption whatever subset it is scored in.
std::uint64_t name_seed(std::string_view name);

// Gaussian noise of sigma_m metres per coordinate on every valid sample (the project's portable
// draws on std::mt19937_64 seeded with `seed`: the same result on every standard library).
void add_marker_noise(MarkerTake& take, double sigma_m, std::uint64_t seed);

// Wraps rotation values outside the limits by +-2 pi where that brings them inside, then clamps every value
// into the limits. Error when the motion does not fit the skeleton.
LimitChanges limit_motion(const Skeleton& skeleton, Motion& motion);
// Wraps like limit_motion, then returns the skeleton with each channel's limits widened to the motion's
// range (the motion is left in the returned skeleton's limits).
Skeleton widen_limits(const Skeleton& skeleton, Motion& motion, LimitChanges* changes = nullptr);

}  // namespace kinrepair
