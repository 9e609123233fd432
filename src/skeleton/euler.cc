#include "kinrepair/skeleton/euler.h"

#include <cmath>
#include <numbers>

#include "kinrepair/core/error.h"

namespace kinrepair {
namespace {

int idx(Axis a) { return static_cast<int>(a); }

// Sign of the sine term at (row, col) of the rotation about `axis`: with u, v the next two axes
// in cyclic order, R(u, v) = -sin and R(v, u) = +sin; 0 elsewhere.
double sine_sign(int axis, int row, int col) {
  const int u = (axis + 1) % 3, v = (axis + 2) % 3;
  if (row == u && col == v) return -1.0;
  if (row == v && col == u) return 1.0;
  return 0.0;
}

// Brings a toward ref by whole turns.
double unwrap_toward(double a, double ref) {
  const double two_pi = 2.0 * std::numbers::pi;
  return a + two_pi * std::round((ref - a) / two_pi);
}

void check_order(const EulerOrder& order) {
  if (!is_valid_euler_order(order))
    throw Error("invalid Euler order " + to_string(order) + ": neighbouring axes must differ");
}

}  // namespace

Eigen::Matrix3d axis_rotation(Axis axis, double radians) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  right_multiply_axis_rotation(m, axis, radians);
  return m;
}

void right_multiply_axis_rotation(Eigen::Matrix3d& m, Axis axis, double radians) {
  const int u = (idx(axis) + 1) % 3, v = (idx(axis) + 2) % 3;
  const double c = std::cos(radians), s = std::sin(radians);
  // Column u becomes M * (c e_u + s e_v), column v becomes M * (-s e_u + c e_v).
  for (int r = 0; r < 3; ++r) {
    const double mu = m(r, u), mv = m(r, v);
    m(r, u) = c * mu + s * mv;
    m(r, v) = c * mv - s * mu;
  }
}

bool is_valid_euler_order(const EulerOrder& order) {
  for (Axis a : order)
    if (idx(a) < 0 || idx(a) > 2) return false;
  return order[0] != order[1] && order[1] != order[2];
}

std::optional<EulerOrder> parse_euler_order(std::string_view text) {
  if (text.size() != 3) return std::nullopt;
  EulerOrder order{};
  for (int i = 0; i < 3; ++i) {
    switch (text[static_cast<std::size_t>(i)]) {
      case 'x':
      case 'X':
        order[static_cast<std::size_t>(i)] = Axis::kX;
        break;
      case 'y':
      case 'Y':
        order[static_cast<std::size_t>(i)] = Axis::kY;
        break;
      case 'z':
      case 'Z':
        order[static_cast<std::size_t>(i)] = Axis::kZ;
        break;
      default:
        return std::nullopt;
    }
  }
  if (!is_valid_euler_order(order)) return std::nullopt;
  return order;
}

std::string to_string(const EulerOrder& order) {
  std::string s;
  for (Axis a : order) s += idx(a) >= 0 && idx(a) <= 2 ? "XYZ"[idx(a)] : '?';
  return s;
}

Eigen::Matrix3d euler_to_matrix(const EulerOrder& order, const Eigen::Vector3d& angles) {
  check_order(order);
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  for (int i = 0; i < 3; ++i) right_multiply_axis_rotation(m, order[static_cast<std::size_t>(i)], angles[i]);
  return m;
}

Eigen::Vector3d matrix_to_euler(const Eigen::Matrix3d& r, const EulerOrder& order,
                                const Eigen::Vector3d* near) {
  check_order(order);
  const int i = idx(order[0]), j = idx(order[1]);
  const bool proper = order[0] == order[2];
  // k: the axis that is neither i nor j.
  const int k = 3 - i - j;
  // Below this the first angle is numerically arbitrary; with a hint we take the hint's (which costs
  // at most ~1e-14 in the composed matrix), without one atan2 still gives a consistent angle.
  constexpr double kLocked = 1e-14;

  // First angle from the column that R_j and the last factor leave in the (j, k) plane.
  double ys, xs;
  if (proper) {
    // Column i: R_i(a) R_j(b) e_i; its (j, k) part is sin(b) * (rotated e_k).
    ys = sine_sign(i, j, k) * sine_sign(j, k, i) * r(j, i);
    xs = sine_sign(j, k, i) * r(k, i);
  } else {
    // Column k: R_i(a) R_j(b) e_k; its (j, k) part is cos(b) * (rotated e_k).
    ys = sine_sign(i, j, k) * r(j, k);
    xs = r(k, k);
  }
  const bool locked = std::hypot(ys, xs) < kLocked;
  const double a = locked && near != nullptr ? (*near)[0] : std::atan2(ys, xs);

  // Remainder M = R_i(-a) R = R_j(b) R_last(c): b and c follow from it without loss at lock.
  Eigen::Matrix3d m = axis_rotation(order[0], -a) * r;
  double b, c;
  if (proper) {
    c = std::atan2(sine_sign(i, j, k) * m(j, k), m(j, j));
    b = std::atan2(sine_sign(j, k, i) * m(k, i), m(i, i));
  } else {
    c = std::atan2(sine_sign(k, j, i) * m(j, i), m(j, j));
    b = std::atan2(sine_sign(j, i, k) * m(i, k), m(k, k));
  }
  Eigen::Vector3d first(a, b, c);
  if (near == nullptr) return first;

  // The other solution: (a + pi, pi - b, c + pi) for Tait-Bryan, (a + pi, -b, c + pi) for proper.
  const double pi = std::numbers::pi;
  Eigen::Vector3d second(a + pi, proper ? -b : pi - b, c + pi);
  if (locked) second = first;
  for (int n = 0; n < 3; ++n) {
    first[n] = unwrap_toward(first[n], (*near)[n]);
    second[n] = unwrap_toward(second[n], (*near)[n]);
  }
  return (first - *near).squaredNorm() <= (second - *near).squaredNorm() ? first : second;
}

}  // namespace kinrepair
