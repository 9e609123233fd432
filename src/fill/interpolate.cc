// Fills from the marker's own valid samples: linear, not-a-knot cubic spline, natural quintic
// (interpolating Woltring) spline and the least-squares "naive polynomial".
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "fill/fill_internal.h"

namespace kinrepair::fill_internal {
namespace {

// The nearest `count` valid frames before the gap (ascending) and after it, skipping invalid frames
// (samples beyond another gap are still measured data).
struct Border {
  std::vector<int> before, after;
};
Border border_frames(const MarkerTake& take, const GapJob& job, int count) {
  Border b;
  for (int f = job.first - 1; f >= 0 && static_cast<int>(b.before.size()) < count; --f)
    if (take.valid(f, job.marker)) b.before.push_back(f);
  std::reverse(b.before.begin(), b.before.end());
  for (int f = job.last + 1; f < take.num_frames() && static_cast<int>(b.after.size()) < count; ++f)
    if (take.valid(f, job.marker)) b.after.push_back(f);
  return b;
}

// Knot times (frames) and positions of the border samples, in time order.
void samples(const MarkerTake& take, int marker, const Border& b, Eigen::VectorXd& t, Eigen::MatrixX3d& y) {
  const int n = static_cast<int>(b.before.size() + b.after.size());
  t.resize(n);
  y.resize(n, 3);
  int k = 0;
  for (const auto* frames : {&b.before, &b.after})
    for (int f : *frames) {
      t(k) = f;
      y.row(k++) = take.position(f, marker).transpose();
    }
}

// Least-squares polynomial of `degree` through (t, y), evaluated at each gap frame. Time is mapped to
// [-1, 1] over the samples' span so that the Vandermonde matrix stays well conditioned.
void polynomial(const Eigen::VectorXd& t, const Eigen::MatrixX3d& y, int degree, const GapJob& job,
                std::vector<Eigen::Vector3d>& out) {
  const double centre = 0.5 * (t.minCoeff() + t.maxCoeff());
  const double half = std::max(0.5 * (t.maxCoeff() - t.minCoeff()), 1.0);
  Eigen::MatrixXd v(t.size(), degree + 1);
  for (int i = 0; i < t.size(); ++i) {
    const double s = (t(i) - centre) / half;
    double p = 1.0;
    for (int d = 0; d <= degree; ++d, p *= s) v(i, d) = p;
  }
  const Eigen::MatrixX3d coef = v.colPivHouseholderQr().solve(y);
  for (int f = job.first; f <= job.last; ++f) {
    const double s = (f - centre) / half;
    Eigen::RowVector3d p = Eigen::RowVector3d::Zero();
    for (int d = degree; d >= 0; --d) p = p * s + coef.row(d);  // Horner
    out.push_back(p.transpose());
  }
}

// Not-a-knot cubic spline through (t, y) (at least 4 samples), evaluated on the gap, which lies
// between knots k and k + 1. Unknowns: the second derivatives at the knots.
void cubic_spline(const Eigen::VectorXd& t, const Eigen::MatrixX3d& y, int k, const GapJob& job,
                  std::vector<Eigen::Vector3d>& out) {
  const int n = static_cast<int>(t.size());
  const Eigen::VectorXd h = t.tail(n - 1) - t.head(n - 1);
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n);
  Eigen::MatrixX3d rhs = Eigen::MatrixX3d::Zero(n, 3);
  for (int i = 1; i + 1 < n; ++i) {  // C2 continuity at the interior knots
    a(i, i - 1) = h(i - 1);
    a(i, i) = 2 * (h(i - 1) + h(i));
    a(i, i + 1) = h(i);
    rhs.row(i) = 6 * ((y.row(i + 1) - y.row(i)) / h(i) - (y.row(i) - y.row(i - 1)) / h(i - 1));
  }
  // Not-a-knot: the third derivative is continuous at the second and the second-to-last knot.
  a(0, 0) = h(1);
  a(0, 1) = -(h(0) + h(1));
  a(0, 2) = h(0);
  a(n - 1, n - 3) = h(n - 2);
  a(n - 1, n - 2) = -(h(n - 3) + h(n - 2));
  a(n - 1, n - 1) = h(n - 3);
  const Eigen::MatrixX3d m = a.partialPivLu().solve(rhs);
  const double hk = h(k);
  for (int f = job.first; f <= job.last; ++f) {
    const double l = t(k + 1) - f, r = f - t(k);
    const Eigen::RowVector3d p = m.row(k) * (l * l * l / (6 * hk)) + m.row(k + 1) * (r * r * r / (6 * hk)) +
                                 (y.row(k) / hk - m.row(k) * (hk / 6)) * l +
                                 (y.row(k + 1) / hk - m.row(k + 1) * (hk / 6)) * r;
    out.push_back(p.transpose());
  }
}

// Natural quintic spline through (t, y) (at least 3 samples): the interpolating limit of Woltring's
// GCVSPL with m = 3, the minimiser of the integral of f'''^2. In its kernel form
// f(s) = sum_i c_i |s - s_i|^5 + a0 + a1 s + a2 s^2 with sum_i c_i s_i^j = 0 (j < 3).
void quintic_spline(const Eigen::VectorXd& t, const Eigen::MatrixX3d& y, const GapJob& job,
                    std::vector<Eigen::Vector3d>& out) {
  const int n = static_cast<int>(t.size());
  const double centre = 0.5 * (t.minCoeff() + t.maxCoeff());
  const double half = std::max(0.5 * (t.maxCoeff() - t.minCoeff()), 1.0);
  const Eigen::VectorXd s = (t.array() - centre) / half;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n + 3, n + 3);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) a(i, j) = std::pow(std::abs(s(i) - s(j)), 5);
    a(i, n) = a(n, i) = 1.0;
    a(i, n + 1) = a(n + 1, i) = s(i);
    a(i, n + 2) = a(n + 2, i) = s(i) * s(i);
  }
  Eigen::MatrixX3d rhs = Eigen::MatrixX3d::Zero(n + 3, 3);
  rhs.topRows(n) = y;
  const Eigen::MatrixX3d c = a.partialPivLu().solve(rhs);
  for (int f = job.first; f <= job.last; ++f) {
    const double u = (f - centre) / half;
    Eigen::RowVector3d p = c.row(n) + u * c.row(n + 1) + u * u * c.row(n + 2);
    for (int i = 0; i < n; ++i) p += std::pow(std::abs(u - s(i)), 5) * c.row(i);
    out.push_back(p.transpose());
  }
}

}  // namespace

GapResult fill_interpolating(const MarkerTake& take, const GapJob& job, FillMethod method,
                             const FillOptions& options) {
  GapResult r;
  r.positions.reserve(job.length());
  if (!job.has_before || !job.has_after) {  // an edge gap (allowed by the caller): hold the one border
    const Eigen::Vector3d hold = take.position(job.has_before ? job.first - 1 : job.last + 1, job.marker);
    r.positions.assign(job.length(), hold);
    r.filled = true;
    return r;
  }
  int per_side = 1;
  switch (method) {
    case FillMethod::kSpline: per_side = options.spline_border_frames; break;
    case FillMethod::kQuintic:
      per_side = std::min(job.length() / 2 + 5, options.quintic_max_border_frames);
      break;
    case FillMethod::kPolynomial: per_side = options.polynomial_border_frames; break;
    default: break;
  }
  const Border b = border_frames(take, job, per_side);
  Eigen::VectorXd t;
  Eigen::MatrixX3d y;
  samples(take, job.marker, b, t, y);
  const int n = static_cast<int>(t.size());
  if (method == FillMethod::kLinear || n == 2) {
    const Eigen::Vector3d p0 = take.position(job.first - 1, job.marker), p1 = take.position(job.last + 1, job.marker);
    const double span = job.length() + 1;
    for (int f = job.first; f <= job.last; ++f) r.positions.push_back(p0 + (f - job.first + 1) / span * (p1 - p0));
  } else if (method == FillMethod::kSpline) {
    if (n >= 4)
      cubic_spline(t, y, static_cast<int>(b.before.size()) - 1, job, r.positions);
    else
      polynomial(t, y, n - 1, job, r.positions);  // 3 samples: the parabola through them
  } else if (method == FillMethod::kQuintic) {
    quintic_spline(t, y, job, r.positions);
  } else {
    polynomial(t, y, std::min(options.polynomial_degree, n - 1), job, r.positions);
  }
  r.filled = true;
  return r;
}

}  // namespace kinrepair::fill_internal
