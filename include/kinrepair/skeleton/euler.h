// Euler-angle helpers: elementary rotations, composition for any 3-axis order and the inverse
// (decomposition of a rotation matrix), robust at gimbal lock.
//
// Convention everywhere in kinrepair: column vectors, right-handed, angles in radians, and an
// order lists the factors left to right: order {Z, Y, X} with angles (a, b, c) is
//   R = Rz(a) * Ry(b) * Rx(c),
// the same as a BVH "Zrotation Yrotation Xrotation" channel list. Tait-Bryan orders (three
// different axes, e.g. ZYX) and proper Euler orders (first == last axis, e.g. ZXZ) are both
// supported; the middle axis must differ from its neighbours.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <string_view>

namespace kinrepair {

enum class Axis : int { kX = 0, kY = 1, kZ = 2 };

using EulerOrder = std::array<Axis, 3>;

// Rotation by `radians` about one coordinate axis (right-hand rule).
Eigen::Matrix3d axis_rotation(Axis axis, double radians);

// M * axis_rotation(axis, radians), computed in place with two column updates (no temporaries);
// the FK inner loop uses it.
void right_multiply_axis_rotation(Eigen::Matrix3d& m, Axis axis, double radians);

// True when the order can be decomposed: axes[0] != axes[1] and axes[1] != axes[2].
bool is_valid_euler_order(const EulerOrder& order);

// "XYZ", "zxz", ... -> order; nullopt for anything else (wrong length, letters, invalid order).
std::optional<EulerOrder> parse_euler_order(std::string_view text);
// "ZYX" etc.
std::string to_string(const EulerOrder& order);

// R = R_{order[0]}(angles[0]) * R_{order[1]}(angles[1]) * R_{order[2]}(angles[2]).
// Throws kinrepair::Error for an invalid order.
Eigen::Matrix3d euler_to_matrix(const EulerOrder& order, const Eigen::Vector3d& angles);

// Angles (radians) with euler_to_matrix(order, angles) == r for a rotation matrix r.
// Tait-Bryan: middle angle in [-pi/2, pi/2], outer angles in (-pi, pi]; proper Euler: middle angle
// in [0, pi]. At or near gimbal lock the outer angles are not unique; the result still composes
// back to r to rounding error (the first angle is fixed first and the other two are solved from
// the remainder, which stays well conditioned).
// With `near`, of the two solutions the one closest to `near` is returned, each angle shifted by
// multiples of 2*pi toward it (keeps decomposed animation curves continuous); at gimbal lock the
// first angle is taken from `near`.
// Throws kinrepair::Error for an invalid order.
Eigen::Vector3d matrix_to_euler(const Eigen::Matrix3d& r, const EulerOrder& order,
                                const Eigen::Vector3d* near = nullptr);

}  // namespace kinrepair
