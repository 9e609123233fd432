// Calibration from markers and an existing solve (see calibrate/from_motion.h for the method).
#include "kinrepair/calibrate/from_motion.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <numeric>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "kinrepair/core/rigid_fit.h"
#include "kinrepair/skeleton/forward_kinematics.h"
#include "kinrepair/subject/skinning.h"

namespace kinrepair {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using Vec7 = Eigen::Matrix<double, 7, 1>;
using Mat7 = Eigen::Matrix<double, 7, 7>;

// Every rank-deficient solve here goes through one dynamic-size decomposition: each fixed-size
// instantiation of CompleteOrthogonalDecomposition costs tens of seconds of compile time, and at
// 6 or 7 unknowns the dynamic one is just as fast in practice.
Eigen::MatrixXd pseudo_inverse(const Eigen::MatrixXd& h) { return h.completeOrthogonalDecomposition().pseudoInverse(); }
Eigen::VectorXd min_norm_solve(const Eigen::MatrixXd& h, const Eigen::VectorXd& g) {
  return h.completeOrthogonalDecomposition().solve(g);
}

// Markers far worse than this weigh less in the lab-transform fit (see the header).
constexpr double kWeightScale = 0.03;
constexpr int kMaxSelections = 5;

struct Sample {
  int frame;   // index into the overlap
  Vector3d y;  // lab, metres
};

// One marker's attachment while fitting: one joint, or a blend of j1 (weight w1) and j2.
struct Fit {
  int j1 = 0, j2 = -1;
  double w1 = 1.0;
  // Parent-child blends: the weight is not identifiable (see blend_fit) and stays at 0.5.
  bool fixed_weight = false;
  Vector3d z1 = Vector3d::Zero(), z2 = Vector3d::Zero();  // skeleton units
  bool operator==(const Fit& o) const { return j1 == o.j1 && j2 == o.j2; }
};

struct Problem {
  const Skeleton* skeleton = nullptr;
  int num_joints = 0;
  std::vector<RigidTransform> globals;  // overlap frames x joints, skeleton units
  std::vector<std::vector<Sample>> samples;  // per used marker
  const RigidTransform* frame_globals(int i) const {
    return globals.data() + static_cast<std::size_t>(i) * num_joints;
  }
  // Blends are tried only between an ancestor and a descendant one or two moving joints apart
  // (joints without channels move rigidly with their parent and do not count): near(a, b) = 1 or 2.
  std::vector<std::vector<std::uint8_t>> near_table;
  int near(int a, int b) const { return near_table[a][b]; }
  // Distance of a point in joint j's frame (skeleton units) to j's bone segments: from its origin
  // to each child's origin (or to its end site), the origin alone for a leaf without one.
  double bone_distance(int j, const Vector3d& z) const {
    auto seg = [&](const Vector3d& end) {
      const double len2 = end.squaredNorm();
      const double u = len2 > 0.0 ? std::clamp(z.dot(end) / len2, 0.0, 1.0) : 0.0;
      return (z - u * end).norm();
    };
    double d = skeleton->joint(j).end_site ? seg(*skeleton->joint(j).end_site) : z.norm();
    for (int c : skeleton->children(j)) {
      const Joint& cj = skeleton->joint(c);
      d = std::min(d, seg(cj.offset));
    }
    return d;
  }
  void build_near() {
    near_table.assign(num_joints, std::vector<std::uint8_t>(num_joints, 0));
    for (int b = 0; b < num_joints; ++b) {
      int steps = 0;
      for (int c = b; skeleton->joint(c).parent >= 0 && steps <= 2; c = skeleton->joint(c).parent) {
        steps += skeleton->joint(c).num_channels() > 0 ? 1 : 0;
        const int a = skeleton->joint(c).parent;
        if (steps >= 1 && steps <= 2) near_table[a][b] = near_table[b][a] = static_cast<std::uint8_t>(steps);
      }
    }
  }
};

Vector3d skin(const Problem& p, int frame, const Fit& fit) {
  const RigidTransform* g = p.frame_globals(frame);
  if (fit.j2 < 0) return g[fit.j1].apply(fit.z1);
  return fit.w1 * g[fit.j1].apply(fit.z1) + (1.0 - fit.w1) * g[fit.j2].apply(fit.z2);
}

// Best offset of one marker on joint j with the lab transform fixed (closed form) and its cost
// (sum of squares, skeleton units^2), over every `stride`-th sample.
double single_fit(const Problem& p, const std::vector<Vector3d>& x, const std::vector<Sample>& s, int j,
                  int stride, Vector3d* z) {
  Vector3d sum = Vector3d::Zero();
  double sq = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < s.size(); i += static_cast<std::size_t>(stride)) {
    const RigidTransform& g = p.frame_globals(s[i].frame)[j];
    const Vector3d q = g.rotation.transpose() * (x[i] - g.translation);
    sum += q;
    sq += q.squaredNorm();
    ++n;
  }
  const Vector3d mean = sum / n;
  if (z) *z = mean;
  return std::max(0.0, sq - n * mean.squaredNorm());
}

// Best blend of joints j1 (ancestor) and j2 with the lab transform fixed:
//   x - T2 = R1 a + R2 b + w1 (T1 - T2),  a = w1 z1, b = w2 z2,  linear least squares.
// For a parent and its child T1 - T2 = -R1 o (o the child's constant offset), so w1 (T1 - T2) is
// absorbed by a and any weight fits equally well: such blends get w1 = 0.5 (`fixed`). Otherwise a
// weight outside [wmin, 1 - wmin] means the data want an extrapolation: no blend (infinite cost).
double blend_fit(const Problem& p, const std::vector<Vector3d>& x, const std::vector<Sample>& s, int j1, int j2,
                 bool fixed, double wmin, Fit* out) {
  Mat7 h = Mat7::Zero();
  Vec7 g = Vec7::Zero();
  double bb = 0.0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const RigidTransform* gl = p.frame_globals(s[i].frame);
    Eigen::Matrix<double, 3, 7> a;
    a << gl[j1].rotation, gl[j2].rotation, gl[j1].translation - gl[j2].translation;
    Vector3d b = x[i] - gl[j2].translation;
    if (fixed) {
      b -= 0.5 * a.col(6);
      a.col(6).setZero();
    }
    h.noalias() += a.transpose() * a;
    g.noalias() += a.transpose() * b;
    bb += b.squaredNorm();
  }
  // Where T1 - T2 stays in the span of R1 and R2 for other reasons (a bone along a hinge axis) the
  // weight is not determined either: its Schur complement in h vanishes. Then w1 = 0.5 as well.
  if (!fixed) {
    const double h66 = h(6, 6);
    const Eigen::Matrix<double, 6, 1> c = h.block<6, 1>(0, 6);
    const double schur = h66 - c.dot(min_norm_solve(h.topLeftCorner<6, 6>(), c));
    if (!(schur > 1e-9 * h66)) return blend_fit(p, x, s, j1, j2, true, wmin, out);
  }
  // Hinges leave one direction of (a, b) undetermined: the minimum-norm solution.
  Vec7 theta = min_norm_solve(h, g);
  const double w1 = fixed ? 0.5 : theta[6];
  if (!(w1 >= wmin && w1 <= 1.0 - wmin)) return std::numeric_limits<double>::infinity();
  out->j1 = j1;
  out->j2 = j2;
  out->w1 = w1;
  out->fixed_weight = fixed;
  out->z1 = theta.head<3>() / w1;
  out->z2 = theta.segment<3>(3) / (1.0 - w1);
  return std::max(0.0, bb - 2.0 * theta.dot(g) + theta.dot(h * theta));
}

struct Selection {
  Fit fit;
  double single_cost = 0.0;  // skeleton units^2, best single joint
};

// Step 2 of the method for one marker.
Selection select_attachment(const Problem& p, const std::vector<Sample>& s, const LabTransform& lab,
                            const CalibrateOptions& o) {
  std::vector<Vector3d> x(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) x[i] = lab.to_skeleton(s[i].y);
  std::vector<std::pair<double, int>> costs;
  std::vector<Vector3d> offsets(static_cast<std::size_t>(p.num_joints));
  for (int j = 0; j < p.num_joints; ++j) costs.emplace_back(single_fit(p, x, s, j, 1, &offsets[j]), j);
  std::sort(costs.begin(), costs.end());
  // Near-ties (a loose solve leaves several joints within a few percent): the marker rides on the
  // bone it is closest to, measured from its offset to the joint's bone segments.
  const double n_s = static_cast<double>(s.size());
  const double best_rms = lab.scale * std::sqrt(costs[0].first / n_s);
  double best_dist = std::numeric_limits<double>::infinity();
  std::size_t pick = 0;
  for (std::size_t i = 0; i < costs.size(); ++i) {
    const double rms = lab.scale * std::sqrt(costs[i].first / n_s);
    if (rms > o.tie_ratio * best_rms + o.tie_margin_m) break;
    const double d = p.bone_distance(costs[i].second, offsets[static_cast<std::size_t>(costs[i].second)]);
    if (d < best_dist) best_dist = d, pick = i;
  }
  std::swap(costs[0], costs[pick]);
  Selection sel;
  sel.fit.j1 = costs[0].second;
  sel.fit.z1 = offsets[static_cast<std::size_t>(sel.fit.j1)];
  sel.single_cost = costs[0].first;
  if (!o.allow_blends) return sel;
  // Pairs of tree-near joints among the best single joints, and every joint near the best one.
  const int k = std::min<int>(o.blend_candidates, p.num_joints);
  std::vector<std::pair<int, int>> pairs;
  auto consider = [&](int a, int b) {
    if (a > b) std::swap(a, b);
    if (a == b || !p.near(a, b) || std::find(pairs.begin(), pairs.end(), std::pair(a, b)) != pairs.end()) return;
    pairs.emplace_back(a, b);
  };
  for (int a = 0; a < k; ++a)
    for (int b = a + 1; b < k; ++b) consider(costs[a].second, costs[b].second);
  for (int j = 0; j < p.num_joints; ++j) consider(sel.fit.j1, j);
  Fit best;
  double best_cost = std::numeric_limits<double>::infinity();
  for (const auto& [ja, jb] : pairs) {
    Fit f;
    const double c = blend_fit(p, x, s, ja, jb, p.near(ja, jb) == 1, o.min_blend_weight, &f);
    if (c < best_cost) best_cost = c, best = f;
  }
  // Keep the blend only when it lowers the RMS clearly (relative and absolute gain, in metres).
  const double n = static_cast<double>(s.size());
  const double rms_single = lab.scale * std::sqrt(sel.single_cost / n);
  const double rms_blend = lab.scale * std::sqrt(best_cost / n);
  if (rms_blend <= (1.0 - o.blend_min_gain) * rms_single && rms_single - rms_blend >= o.blend_min_gain_m) {
    sel.fit = best;
  }
  return sel;
}

// Weighted Umeyama similarity: (s, R, t) minimising sum w |y - (s R p + t)|^2. The same fit as
// core/rigid_fit.h with its similarity scale, written out here because its rotation is evaluated
// straight into the result, which Eigen does in another order than fit_rigid (an ulp per coefficient):
// the calibrations the accuracy suite's tables were measured with keep their bits (with fit_rigid,
// CMU 135_02's calibrated subject moved in the last digits and its repair's damage figure by 0.4 %).
LabTransform umeyama(const std::vector<Vector3d>& p, const std::vector<Vector3d>& y, const std::vector<double>& w) {
  double wsum = 0.0;
  Vector3d mp = Vector3d::Zero(), my = Vector3d::Zero();
  for (std::size_t i = 0; i < p.size(); ++i) {
    wsum += w[i];
    mp += w[i] * p[i];
    my += w[i] * y[i];
  }
  mp /= wsum;
  my /= wsum;
  Matrix3d cov = Matrix3d::Zero();
  double var = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    cov.noalias() += w[i] * (y[i] - my) * (p[i] - mp).transpose();
    var += w[i] * (p[i] - mp).squaredNorm();
  }
  Eigen::JacobiSVD<Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Matrix3d d = Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) d(2, 2) = -1.0;
  LabTransform lab;
  lab.rotation = svd.matrixU() * d * svd.matrixV().transpose();
  lab.scale = (svd.singularValues().asDiagonal() * d).trace() / var;
  lab.translation = my - lab.scale * lab.rotation * mp;
  return lab;
}

// The 24 proper rotations that map coordinate axes to (signed) coordinate axes.
std::vector<Matrix3d> axis_rotations() {
  std::vector<Matrix3d> out;
  std::array<int, 3> perm = {0, 1, 2};
  do {
    for (int signs = 0; signs < 8; ++signs) {
      Matrix3d r = Matrix3d::Zero();
      for (int i = 0; i < 3; ++i) r(i, perm[static_cast<std::size_t>(i)]) = (signs >> i) & 1 ? -1.0 : 1.0;
      if (r.determinant() > 0.0) out.push_back(r);
    }
  } while (std::next_permutation(perm.begin(), perm.end()));
  return out;
}

// Step 1 of the method.
LabTransform initial_lab(const Problem& p, const Skeleton& skeleton, const CalibrateOptions& o, int frames) {
  // Per frame: marker centroid (lab) and mean joint position (skeleton), on a subset of frames.
  const int stride = std::max(1, frames / std::max(1, o.search_frames));
  std::vector<Vector3d> centroid(static_cast<std::size_t>(frames), Vector3d::Zero());
  std::vector<int> count(static_cast<std::size_t>(frames), 0);
  std::vector<double> spread_y(static_cast<std::size_t>(frames), 0.0);
  for (const auto& s : p.samples) {
    for (const auto& smp : s) {
      centroid[static_cast<std::size_t>(smp.frame)] += smp.y;
      ++count[static_cast<std::size_t>(smp.frame)];
    }
  }
  for (int f = 0; f < frames; ++f) if (count[f] > 0) centroid[f] /= count[f];
  for (const auto& s : p.samples)
    for (const auto& smp : s) spread_y[smp.frame] += (smp.y - centroid[smp.frame]).squaredNorm();
  std::vector<Vector3d> traj_p, traj_y;
  double sy = 0.0, sp = 0.0;
  for (int f = 0; f < frames; f += stride) {
    if (count[f] == 0) continue;
    const RigidTransform* g = p.frame_globals(f);
    Vector3d mean = Vector3d::Zero();
    for (int j = 0; j < p.num_joints; ++j) mean += g[j].translation;
    mean /= p.num_joints;
    double spread_p = 0.0;
    for (int j = 0; j < p.num_joints; ++j) spread_p += (g[j].translation - mean).squaredNorm();
    sp += spread_p / p.num_joints;
    sy += spread_y[f] / count[f];
    traj_p.push_back(mean);
    traj_y.push_back(centroid[f]);
  }
  double scale = skeleton.metres_per_unit();
  if (!(scale > 0.0)) scale = sp > 0.0 ? std::sqrt(sy / sp) : 1.0;

  std::vector<Matrix3d> candidates = axis_rotations();
  if (traj_p.size() >= 3) {
    const LabTransform traj = umeyama(traj_p, traj_y, std::vector<double>(traj_p.size(), 1.0));
    if (traj.rotation.allFinite()) candidates.push_back(traj.rotation);
  }
  Vector3d mp = Vector3d::Zero(), my = Vector3d::Zero();
  for (std::size_t i = 0; i < traj_p.size(); ++i) mp += traj_p[i], my += traj_y[i];
  mp /= static_cast<double>(traj_p.size());
  my /= static_cast<double>(traj_p.size());

  // Score each rotation by the best single-joint fit of every marker, on the subset of samples.
  LabTransform best;
  double best_cost = std::numeric_limits<double>::infinity();
  for (const Matrix3d& r : candidates) {
    LabTransform lab;
    lab.scale = scale;
    lab.rotation = r;
    lab.translation = my - scale * r * mp;
    double total = 0.0;
    for (const auto& s : p.samples) {
      const int sstride = std::max<int>(1, static_cast<int>(s.size()) / std::max(1, o.search_frames));
      std::vector<Vector3d> x(s.size());
      for (std::size_t i = 0; i < s.size(); i += static_cast<std::size_t>(sstride)) x[i] = lab.to_skeleton(s[i].y);
      double m = std::numeric_limits<double>::infinity();
      for (int j = 0; j < p.num_joints; ++j) m = std::min(m, single_fit(p, x, s, j, sstride, nullptr));
      total += m;
    }
    if (total < best_cost) best_cost = total, best = lab;
  }
  return best;
}

// Step 3, R fixed: exact linear least squares in (offsets, s, t) via the Schur complement. With
// ytil = R^T y: ytil = A theta_m + s c + tau (tau = R^T t); single: A = R_j, c = T_j, theta = s z;
// blend: A = [R1 R2 (T1 - T2)], c = T2, theta = (s w1 z1, s w2 z2, s w1).
template <int D>
struct Block {
  Eigen::Matrix<double, D, D> hmm = Eigen::Matrix<double, D, D>::Zero();
  Eigen::Matrix<double, D, 4> hmg = Eigen::Matrix<double, D, 4>::Zero();
  Eigen::Matrix<double, D, 1> bm = Eigen::Matrix<double, D, 1>::Zero();
};

template <int D>
void accumulate(const Problem& p, const std::vector<Sample>& s, const Fit& fit, const Matrix3d& r, double w,
                Block<D>& blk, Eigen::Matrix4d& hgg, Eigen::Vector4d& bg) {
  for (const Sample& smp : s) {
    const RigidTransform* g = p.frame_globals(smp.frame);
    Eigen::Matrix<double, 3, D> a;
    Vector3d c;
    if constexpr (D == 3) {
      a = g[fit.j1].rotation;
      c = g[fit.j1].translation;
    } else {
      a << g[fit.j1].rotation, g[fit.j2].rotation, g[fit.j1].translation - g[fit.j2].translation;
      c = g[fit.j2].translation;
      if (fit.fixed_weight) {
        c += fit.w1 * a.col(6);
        a.col(6).setZero();
      }
    }
    Eigen::Matrix<double, 3, 4> b;
    b << c, Matrix3d::Identity();
    const Vector3d yt = r.transpose() * smp.y;
    blk.hmm.noalias() += w * a.transpose() * a;
    blk.hmg.noalias() += w * a.transpose() * b;
    blk.bm.noalias() += w * a.transpose() * yt;
    hgg.noalias() += w * b.transpose() * b;
    bg.noalias() += w * b.transpose() * yt;
  }
}

void linear_step(const Problem& p, std::vector<Fit>& fits, const std::vector<double>& weights, LabTransform& lab) {
  const Matrix3d r = lab.rotation;
  Eigen::Matrix4d hgg = Eigen::Matrix4d::Zero();
  Eigen::Vector4d bg = Eigen::Vector4d::Zero();
  std::vector<Block<3>> singles(fits.size());
  std::vector<Block<7>> blends(fits.size());
  // Accumulate the blocks; eliminate each marker's block into the 4x4 global system.
  Eigen::Matrix4d schur = Eigen::Matrix4d::Zero();
  Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
  std::vector<Eigen::MatrixXd> inv(fits.size());
  for (std::size_t m = 0; m < fits.size(); ++m) {
    Eigen::Matrix4d hg = Eigen::Matrix4d::Zero();
    Eigen::Vector4d b = Eigen::Vector4d::Zero();
    if (fits[m].j2 < 0) {
      accumulate<3>(p, p.samples[m], fits[m], r, weights[m], singles[m], hg, b);
      const Matrix3d hi = singles[m].hmm.inverse();
      schur -= singles[m].hmg.transpose() * hi * singles[m].hmg;
      rhs -= singles[m].hmg.transpose() * hi * singles[m].bm;
      inv[m] = hi;
    } else {
      accumulate<7>(p, p.samples[m], fits[m], r, weights[m], blends[m], hg, b);
      const Mat7 hi = pseudo_inverse(blends[m].hmm);
      schur -= blends[m].hmg.transpose() * hi * blends[m].hmg;
      rhs -= blends[m].hmg.transpose() * hi * blends[m].bm;
      inv[m] = hi;
    }
    hgg += hg;
    bg += b;
  }
  schur += hgg;
  rhs += bg;
  const Eigen::Vector4d glob = schur.ldlt().solve(rhs);
  if (!glob.allFinite() || !(glob[0] > 0.0)) return;  // degenerate: keep the Umeyama estimate
  const double s = glob[0];
  lab.scale = s;
  lab.translation = r * glob.tail<3>();
  // Back-substitute the per-marker unknowns.
  for (std::size_t m = 0; m < fits.size(); ++m) {
    Fit& f = fits[m];
    if (f.j2 < 0) {
      const Vector3d th = inv[m] * (singles[m].bm - singles[m].hmg * glob);
      f.z1 = th / s;
    } else {
      const Eigen::Matrix<double, 7, 1> th = inv[m] * (blends[m].bm - blends[m].hmg * glob);
      if (f.fixed_weight) {
        f.z1 = th.head<3>() / (s * f.w1);
        f.z2 = th.segment<3>(3) / (s * (1.0 - f.w1));
        continue;
      }
      const double w1 = th[6] / s;
      if (!(w1 > 0.0 && w1 < 1.0)) continue;  // keep the previous offsets rather than a broken blend
      f.w1 = w1;
      f.z1 = th.head<3>() / th[6];
      f.z2 = th.segment<3>(3) / (s - th[6]);
    }
  }
}

// Step 3, offsets fixed: weighted Umeyama of the skinned points to the observed markers.
void similarity_step(const Problem& p, const std::vector<Fit>& fits, const std::vector<double>& weights,
                     LabTransform& lab) {
  std::vector<Vector3d> pts, obs;
  std::vector<double> w;
  for (std::size_t m = 0; m < fits.size(); ++m) {
    for (const Sample& smp : p.samples[m]) {
      pts.push_back(skin(p, smp.frame, fits[m]));
      obs.push_back(smp.y);
      w.push_back(weights[m]);
    }
  }
  const LabTransform next = umeyama(pts, obs, w);
  if (next.rotation.allFinite() && next.scale > 0.0 && std::isfinite(next.scale)) lab = next;
}

// Levenberg-Marquardt on every parameter at once, attachments fixed: the alternation above
// converges only linearly where scale, rotation and offsets trade off. Globals (rotation increment,
// s, t) and each marker's (z) or (z1, z2, w1) form a block-arrow system, solved by a Schur complement.
template <int D>
void lm_accumulate(const Problem& p, const std::vector<Sample>& s, const Fit& f, const LabTransform& lab, double w,
                   Eigen::Matrix<double, D, D>& hmm, Eigen::Matrix<double, D, 7>& hmg,
                   Eigen::Matrix<double, D, 1>& bm, Mat7& hgg, Vec7& bg) {
  const Matrix3d sr = lab.scale * lab.rotation;
  for (const Sample& smp : s) {
    const RigidTransform* g = p.frame_globals(smp.frame);
    Eigen::Matrix<double, 3, D> jm;
    Vector3d pt;
    if constexpr (D == 3) {
      pt = g[f.j1].apply(f.z1);
      jm = sr * g[f.j1].rotation;
    } else {
      const Vector3d a = g[f.j1].apply(f.z1), b = g[f.j2].apply(f.z2);
      pt = f.w1 * a + (1.0 - f.w1) * b;
      jm << f.w1 * sr * g[f.j1].rotation, (1.0 - f.w1) * sr * g[f.j2].rotation, sr * (a - b);
      if (f.fixed_weight) jm.col(6).setZero();
    }
    const Vector3d q = lab.rotation * pt;
    const Vector3d e = lab.scale * q + lab.translation - smp.y;
    Eigen::Matrix<double, 3, 7> jg;
    Matrix3d cross;
    const Vector3d sq = lab.scale * q;
    cross << 0, sq.z(), -sq.y(), -sq.z(), 0, sq.x(), sq.y(), -sq.x(), 0;  // d(exp(d) sq)/dd = -[sq]x
    jg << cross, q, Matrix3d::Identity();
    hmm.noalias() += w * jm.transpose() * jm;
    hmg.noalias() += w * jm.transpose() * jg;
    bm.noalias() += w * jm.transpose() * e;
    hgg.noalias() += w * jg.transpose() * jg;
    bg.noalias() += w * jg.transpose() * e;
  }
}

struct LmSystem {
  Mat7 hgg = Mat7::Zero();
  Vec7 bg = Vec7::Zero();
  std::vector<Eigen::MatrixXd> hmm, hmg;
  std::vector<Eigen::VectorXd> bm;
};

LmSystem lm_build(const Problem& p, const std::vector<Fit>& fits, const std::vector<double>& weights,
                  const LabTransform& lab) {
  LmSystem sys;
  sys.hmm.resize(fits.size());
  sys.hmg.resize(fits.size());
  sys.bm.resize(fits.size());
  for (std::size_t m = 0; m < fits.size(); ++m) {
    if (fits[m].j2 < 0) {
      Matrix3d hmm = Matrix3d::Zero();
      Eigen::Matrix<double, 3, 7> hmg = Eigen::Matrix<double, 3, 7>::Zero();
      Vector3d bm = Vector3d::Zero();
      lm_accumulate<3>(p, p.samples[m], fits[m], lab, weights[m], hmm, hmg, bm, sys.hgg, sys.bg);
      sys.hmm[m] = hmm, sys.hmg[m] = hmg, sys.bm[m] = bm;
    } else {
      Mat7 hmm = Mat7::Zero(), hmg = Mat7::Zero();
      Vec7 bm = Vec7::Zero();
      lm_accumulate<7>(p, p.samples[m], fits[m], lab, weights[m], hmm, hmg, bm, sys.hgg, sys.bg);
      sys.hmm[m] = hmm, sys.hmg[m] = hmg, sys.bm[m] = bm;
    }
  }
  return sys;
}

// The damped step applied to copies of the parameters.
void lm_apply(const LmSystem& sys, double lambda, const std::vector<Fit>& fits, const LabTransform& lab,
              std::vector<Fit>& fits_out, LabTransform& lab_out) {
  Mat7 schur = sys.hgg;
  schur.diagonal() *= 1.0 + lambda;
  Vec7 rhs = -sys.bg;
  std::vector<Eigen::MatrixXd> inv(fits.size());
  for (std::size_t m = 0; m < fits.size(); ++m) {
    Eigen::MatrixXd h = sys.hmm[m];
    h.diagonal() *= 1.0 + lambda;
    // Pseudo-inverse: a fixed weight or a hinge leaves a block singular.
    inv[m] = pseudo_inverse(h);
    schur -= sys.hmg[m].transpose() * inv[m] * sys.hmg[m];
    rhs += sys.hmg[m].transpose() * inv[m] * sys.bm[m];
  }
  const Vec7 dg = schur.ldlt().solve(rhs);
  lab_out = lab;
  const Vector3d dth = dg.head<3>();
  if (dth.norm() > 0.0)
    lab_out.rotation = Eigen::AngleAxisd(dth.norm(), dth.normalized()).toRotationMatrix() * lab.rotation;
  lab_out.scale = lab.scale + dg[3];
  lab_out.translation = lab.translation + dg.tail<3>();
  fits_out = fits;
  for (std::size_t m = 0; m < fits.size(); ++m) {
    const Eigen::VectorXd dm = -inv[m] * (sys.bm[m] + sys.hmg[m] * dg);
    Fit& f = fits_out[m];
    f.z1 += dm.head<3>();
    if (f.j2 >= 0) {
      f.z2 += dm.segment<3>(3);
      if (!f.fixed_weight) f.w1 = std::clamp(f.w1 + dm[6], 1e-3, 1.0 - 1e-3);
    }
  }
}

// Per-marker sum of squared errors (metres^2) and the largest error.
void residuals(const Problem& p, const std::vector<Fit>& fits, const LabTransform& lab, std::vector<double>& sse,
               std::vector<double>& max_err) {
  sse.assign(fits.size(), 0.0);
  max_err.assign(fits.size(), 0.0);
  for (std::size_t m = 0; m < fits.size(); ++m) {
    for (const Sample& smp : p.samples[m]) {
      const double e = (lab.to_lab(skin(p, smp.frame, fits[m])) - smp.y).norm();
      sse[m] += e * e;
      max_err[m] = std::max(max_err[m], e);
    }
  }
}

double weighted_cost(const std::vector<double>& sse, const std::vector<double>& weights) {
  double c = 0.0;
  for (std::size_t m = 0; m < sse.size(); ++m) c += weights[m] * sse[m];
  return c;
}

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

}  // namespace

void CalibrateOptions::validate() const {
  if (min_samples < 1) throw Error(fmt::format("calibrate: min_samples must be >= 1, not {}", min_samples));
  if (blend_candidates < 2 && allow_blends)
    throw Error(fmt::format("calibrate: blend_candidates must be >= 2, not {}", blend_candidates));
  if (!(blend_min_gain >= 0.0 && blend_min_gain < 1.0))
    throw Error(fmt::format("calibrate: blend_min_gain must be in [0, 1), not {}", blend_min_gain));
  if (!(blend_min_gain_m >= 0.0)) throw Error("calibrate: blend_min_gain_m must be >= 0");
  if (!(min_blend_weight > 0.0 && min_blend_weight < 0.5))
    throw Error(fmt::format("calibrate: min_blend_weight must be in (0, 0.5), not {}", min_blend_weight));
  if (max_rounds < 1) throw Error(fmt::format("calibrate: max_rounds must be >= 1, not {}", max_rounds));
  if (!(tolerance >= 0.0)) throw Error("calibrate: tolerance must be >= 0");
  if (search_frames < 1) throw Error(fmt::format("calibrate: search_frames must be >= 1, not {}", search_frames));
}

Calibration calibrate_from_motion(const MarkerTake& take, const Skeleton& skeleton, const Motion& motion,
                                  const CalibrateOptions& options) {
  options.validate();
  if (motion.num_channels != skeleton.num_channels())
    throw Error(fmt::format("calibrate: the motion has {} channels, its skeleton {}", motion.num_channels,
                            skeleton.num_channels()));
  // Frames: motion frame k <-> take frame k + offset, over the overlap.
  if (!options.frame_offset && take.num_frames() != motion.num_frames)
    throw Error(fmt::format("calibrate: the take has {} frames and the motion {}; give a frame offset to "
                            "calibrate on their overlap",
                            take.num_frames(), motion.num_frames));
  const int offset = options.frame_offset.value_or(0);
  const int k0 = std::max(0, -offset), k1 = std::min(motion.num_frames, take.num_frames() - offset);
  const int frames = k1 - k0;
  if (frames < 2)
    throw Error(fmt::format("calibrate: frame offset {} leaves {} overlapping frames of the take ({}) and the "
                            "motion ({})",
                            offset, std::max(frames, 0), take.num_frames(), motion.num_frames));

  Calibration result;
  CalibrationReport& rep = result.report;
  rep.frames = frames;
  rep.frame_offset = offset;
  rep.metres_per_unit = skeleton.metres_per_unit();

  // Markers to use: labelled, not excluded, not duplicated, valid often enough.
  Problem p;
  p.skeleton = &skeleton;
  p.num_joints = skeleton.num_joints();
  p.build_near();
  std::vector<int> columns;
  std::vector<std::string> labels, never_valid;
  std::map<std::string, int> seen;
  for (int c = 0; c < take.num_markers(); ++c) {
    const std::string& full = take.labels[static_cast<std::size_t>(c)];
    const std::string label(strip_subject_prefix(full));
    if (label.empty() || label[0] == '*') {
      rep.skipped.push_back(full);
      rep.diagnostics.warn({}, fmt::format("unlabelled point '{}' left out", full));
      continue;
    }
    const bool excluded = std::any_of(options.exclude.begin(), options.exclude.end(), [&](const std::string& e) {
      return e == full || std::string(strip_subject_prefix(e)) == label;
    });
    if (excluded) {
      rep.skipped.push_back(full);
      continue;
    }
    if (auto it = seen.find(label); it != seen.end())
      throw Error(fmt::format("calibrate: take labels '{}' and '{}' are the same marker; exclude one",
                              take.labels[static_cast<std::size_t>(it->second)], full));
    seen[label] = c;
    std::vector<Sample> s;
    for (int k = k0; k < k1; ++k)
      if (take.valid(k + offset, c)) s.push_back({k - k0, take.position(k + offset, c)});
    if (static_cast<int>(s.size()) < options.min_samples) {
      never_valid.push_back(full);
      continue;
    }
    columns.push_back(c);
    labels.push_back(label);
    p.samples.push_back(std::move(s));
  }
  if (!never_valid.empty()) {
    const std::string msg = fmt::format("{} marker(s) valid in fewer than {} of the {} frames: {}", never_valid.size(),
                                        options.min_samples, frames, join(never_valid));
    if (!options.skip_never_valid) throw Error("calibrate: " + msg + " (skip them or exclude them)");
    rep.diagnostics.warn({}, msg + ": left out");
    for (const auto& n : never_valid) rep.skipped.push_back(n);
  }
  if (p.samples.size() < 3)
    throw Error(fmt::format("calibrate: {} usable markers; at least 3 are needed", p.samples.size()));

  // Global joint transforms of the overlap.
  p.globals.resize(static_cast<std::size_t>(frames) * p.num_joints);
  for (int k = k0; k < k1; ++k)
    forward_kinematics(skeleton, motion.frame(k), p.globals.data() + static_cast<std::size_t>(k - k0) * p.num_joints);

  // Step 1, then alternate steps 2 and 3 until the attachments settle.
  LabTransform lab = initial_lab(p, skeleton, options, frames);
  const std::size_t nm = p.samples.size();
  std::vector<Fit> fits(nm);
  std::vector<double> single_cost(nm), weights(nm, 1.0), sse, max_err;
  for (int sel = 0; sel < kMaxSelections; ++sel) {
    bool changed = false;
    for (std::size_t m = 0; m < nm; ++m) {
      const Selection s = select_attachment(p, p.samples[m], lab, options);
      changed |= !(s.fit == fits[m]) || sel == 0;
      fits[m] = s.fit;
      single_cost[m] = s.single_cost;
    }
    if (!changed) break;
    residuals(p, fits, lab, sse, max_err);
    for (std::size_t m = 0; m < nm; ++m) {
      const double rms = std::sqrt(sse[m] / static_cast<double>(p.samples[m].size()));
      weights[m] = 1.0 / (1.0 + (rms / kWeightScale) * (rms / kWeightScale));
    }
    double cost = weighted_cost(sse, weights);
    // A few alternation rounds to get close, then Levenberg-Marquardt on everything.
    for (int round = 0; round < 3; ++round) {
      similarity_step(p, fits, weights, lab);
      linear_step(p, fits, weights, lab);
    }
    residuals(p, fits, lab, sse, max_err);
    cost = weighted_cost(sse, weights);
    rep.converged = cost < 1e-28;
    double lambda = 1e-6;
    for (int round = 0; round < options.max_rounds && !rep.converged; ++round) {
      ++rep.rounds;
      const LmSystem sys = lm_build(p, fits, weights, lab);
      bool accepted = false;
      for (int tries = 0; tries < 10 && !accepted; ++tries) {
        std::vector<Fit> trial_fits;
        LabTransform trial_lab;
        lm_apply(sys, lambda, fits, lab, trial_fits, trial_lab);
        if (!(trial_lab.scale > 0.0) || !trial_lab.rotation.allFinite()) {
          lambda *= 10.0;
          continue;
        }
        residuals(p, trial_fits, trial_lab, sse, max_err);
        const double next = weighted_cost(sse, weights);
        if (next <= cost) {
          accepted = true;
          const bool done = next >= cost * (1.0 - options.tolerance) || next < 1e-28;
          fits = std::move(trial_fits);
          lab = trial_lab;
          cost = next;
          lambda = std::max(lambda * 0.1, 1e-12);
          rep.converged = done;
        } else {
          lambda *= 10.0;
        }
      }
      if (!accepted) rep.converged = true;  // no step lowers the cost: a minimum to rounding
    }
  }

  // Subject and report.
  residuals(p, fits, lab, sse, max_err);
  Subject& subject = result.subject;
  subject.name = options.name;
  subject.skeleton = skeleton;
  subject.lab = lab;
  double total_sse = 0.0;
  std::size_t total_n = 0;
  for (std::size_t m = 0; m < nm; ++m) {
    LayoutMarker lm;
    lm.label = labels[m];
    const Fit& f = fits[m];
    if (f.j2 < 0) {
      lm.attachments.push_back({f.j1, 1.0, f.z1});
    } else {
      lm.attachments.push_back({f.j1, f.w1, f.z1});
      lm.attachments.push_back({f.j2, 1.0 - f.w1, f.z2});
    }
    MarkerCalibration mc;
    mc.label = labels[m];
    mc.take_column = columns[m];
    mc.attachments = lm.attachments;
    mc.samples = static_cast<int>(p.samples[m].size());
    mc.rms = std::sqrt(sse[m] / mc.samples);
    mc.max_error = max_err[m];
    mc.single_rms = f.j2 < 0 ? mc.rms : lab.scale * std::sqrt(single_cost[m] / mc.samples);
    subject.layout.markers.push_back(std::move(lm));
    rep.markers.push_back(std::move(mc));
    total_sse += sse[m];
    total_n += p.samples[m].size();
  }
  rep.rms = std::sqrt(total_sse / static_cast<double>(total_n));
  subject.validate();
  return result;
}

std::string CalibrationReport::to_text(const Subject& subject) const {
  std::string out = fmt::format("{:<8} {:<26} {:>11} {:>7} {:>9} {:>9} {:>11}\n", "marker", "joint(s)", "weights",
                                "samples", "rms mm", "max mm", "single mm");
  for (const auto& m : markers) {
    std::string joints, weights;
    for (const auto& a : m.attachments) {
      joints += (joints.empty() ? "" : "+") + subject.skeleton.joint(a.joint).name;
      weights += fmt::format("{}{:.2f}", weights.empty() ? "" : "/", a.weight);
    }
    out += fmt::format("{:<8} {:<26} {:>11} {:>7} {:>9.2f} {:>9.2f} {:>11.2f}\n", m.label, joints, weights,
                       m.samples, 1e3 * m.rms, 1e3 * m.max_error, 1e3 * m.single_rms);
  }
  const LabTransform& lab = subject.lab;
  out += fmt::format("lab: scale {:.6f} m/unit", lab.scale);
  if (metres_per_unit > 0.0)
    out += fmt::format(" (skeleton unit {:.6f} m: ratio {:.4f})", metres_per_unit, lab.scale / metres_per_unit);
  out += "\n     rotation";
  for (int r = 0; r < 3; ++r)
    out += fmt::format(" [{:+.5f} {:+.5f} {:+.5f}]", lab.rotation(r, 0), lab.rotation(r, 1), lab.rotation(r, 2));
  out += fmt::format("\n     translation [{:.4f} {:.4f} {:.4f}] m\n", lab.translation.x(), lab.translation.y(),
                     lab.translation.z());
  out += fmt::format("RMS {:.2f} mm over {} markers, {} frames (take frame = motion frame {:+d}), {} rounds{}\n",
                     1e3 * rms, markers.size(), frames, frame_offset, rounds, converged ? "" : " (not converged)");
  return out;
}

SkinnedResiduals skinned_residuals(const Subject& subject, const MarkerTake& take, const Motion& motion,
                                   int frame_offset) {
  const Skeleton& sk = subject.skeleton;
  if (motion.num_channels != sk.num_channels())
    throw Error(fmt::format("the motion has {} channels, the subject's skeleton {}", motion.num_channels,
                            sk.num_channels()));
  MatchOptions mo;
  mo.allow_missing = true;
  const MarkerMatch match = match_markers(subject.layout, take, mo);
  const int k0 = std::max(0, -frame_offset), k1 = std::min(motion.num_frames, take.num_frames() - frame_offset);
  if (k1 <= k0) throw Error(fmt::format("frame offset {} leaves no overlap of take and motion", frame_offset));
  const int nm = subject.layout.num_markers();
  SkinnedResiduals r;
  r.frames = k1 - k0;
  r.marker_rms.assign(static_cast<std::size_t>(nm), 0.0);
  r.marker_samples.assign(static_cast<std::size_t>(nm), 0);
  r.frame_rms.assign(static_cast<std::size_t>(r.frames), 0.0);
  std::vector<RigidTransform> g(static_cast<std::size_t>(sk.num_joints()));
  std::vector<Vector3d> x(static_cast<std::size_t>(nm));
  double total = 0.0;
  long n = 0;
  for (int k = k0; k < k1; ++k) {
    forward_kinematics(sk, motion.frame(k), g.data());
    skin_markers(subject, g.data(), x.data());
    double fs = 0.0;
    int fn = 0;
    for (int m = 0; m < nm; ++m) {
      const int c = match.take_column[static_cast<std::size_t>(m)];
      if (c < 0 || !take.valid(k + frame_offset, c)) continue;
      const double e2 = (x[m] - take.position(k + frame_offset, c)).squaredNorm();
      r.marker_rms[m] += e2;
      ++r.marker_samples[m];
      fs += e2;
      ++fn;
    }
    if (fn > 0) r.frame_rms[k - k0] = std::sqrt(fs / fn);
    total += fs;
    n += fn;
  }
  for (int m = 0; m < nm; ++m)
    if (r.marker_samples[m] > 0) r.marker_rms[m] = std::sqrt(r.marker_rms[m] / r.marker_samples[m]);
  r.rms = n > 0 ? std::sqrt(total / static_cast<double>(n)) : 0.0;
  return r;
}

MotionDifference compare_motions(const Skeleton& skeleton, const Motion& a, const Motion& b, double scale) {
  if (a.num_frames != b.num_frames || a.num_channels != skeleton.num_channels() ||
      b.num_channels != skeleton.num_channels())
    throw Error(fmt::format("compare: motions of {} and {} frames, {} and {} channels (skeleton {})", a.num_frames,
                            b.num_frames, a.num_channels, b.num_channels, skeleton.num_channels()));
  const int nj = skeleton.num_joints();
  std::vector<RigidTransform> ga(static_cast<std::size_t>(nj)), gb(static_cast<std::size_t>(nj));
  MotionDifference d;
  double sp = 0.0, sa = 0.0;
  for (int f = 0; f < a.num_frames; ++f) {
    forward_kinematics(skeleton, a.frame(f), ga.data());
    forward_kinematics(skeleton, b.frame(f), gb.data());
    for (int j = 0; j < nj; ++j) {
      const double dp = scale * (ga[j].translation - gb[j].translation).norm();
      const double ang = Eigen::AngleAxisd(Matrix3d(ga[j].rotation.transpose() * gb[j].rotation)).angle();
      sp += dp;
      sa += ang;
      d.max_position = std::max(d.max_position, dp);
      d.max_angle = std::max(d.max_angle, ang);
    }
  }
  const double n = std::max(1.0, static_cast<double>(a.num_frames) * nj);
  d.mean_position = sp / n;
  d.mean_angle = sa / n;
  return d;
}

LabMotionDifference compare_motions_in_lab(const Skeleton& skeleton_a, const Motion& a, const LabTransform& lab_a,
                                           const Skeleton& skeleton_b, const Motion& b, const LabTransform& lab_b,
                                           const std::vector<std::uint8_t>& use) {
  if (a.num_frames != b.num_frames || a.num_channels != skeleton_a.num_channels() ||
      b.num_channels != skeleton_b.num_channels() || (!use.empty() && use.size() != static_cast<std::size_t>(a.num_frames)))
    throw Error(fmt::format("compare: motions of {} and {} frames, {} and {} channels (skeletons {} and {})",
                            a.num_frames, b.num_frames, a.num_channels, b.num_channels, skeleton_a.num_channels(),
                            skeleton_b.num_channels()));
  std::vector<int> ja, jb;
  for (int j = 0; j < skeleton_a.num_joints(); ++j) {
    const int k = skeleton_b.find_joint(skeleton_a.joint(j).name);
    if (k >= 0) ja.push_back(j), jb.push_back(k);
  }
  if (ja.empty()) throw Error("compare: the two skeletons have no joint name in common");
  const std::size_t nj = ja.size();
  std::vector<RigidTransform> ga(static_cast<std::size_t>(skeleton_a.num_joints())),
      gb(static_cast<std::size_t>(skeleton_b.num_joints()));
  // Two passes: the per-joint constants, then what is left after removing them.
  LabMotionDifference out;
  out.joints.resize(nj);
  std::vector<Matrix3d> rsum(nj, Matrix3d::Zero());
  std::vector<Matrix3d> rmean(nj, Matrix3d::Identity());
  double sp = 0.0, sa = 0.0, rp = 0.0, ra = 0.0, count = 0.0;
  for (int pass = 0; pass < 2; ++pass) {
    for (int f = 0; f < a.num_frames; ++f) {
      if (!use.empty() && !use[static_cast<std::size_t>(f)]) continue;
      forward_kinematics(skeleton_a, a.frame(f), ga.data());
      forward_kinematics(skeleton_b, b.frame(f), gb.data());
      for (std::size_t i = 0; i < nj; ++i) {
        const RigidTransform& x = ga[static_cast<std::size_t>(ja[i])];
        const RigidTransform& y = gb[static_cast<std::size_t>(jb[i])];
        const Matrix3d ra_ = lab_a.rotation * x.rotation, rb_ = lab_b.rotation * y.rotation;
        const Vector3d d = lab_b.to_lab(y.translation) - lab_a.to_lab(x.translation);
        const Vector3d local = ra_.transpose() * d;
        const Matrix3d rel = ra_.transpose() * rb_;
        JointDifference& jd = out.joints[i];
        if (pass == 0) {
          const double ang = Eigen::AngleAxisd(rel).angle();
          jd.mean_offset += local;
          jd.mean_position += d.norm();
          jd.mean_angle += ang;
          rsum[i] += rel;
          sp += d.norm(), sa += ang, count += 1.0;
          out.overall.max_position = std::max(out.overall.max_position, d.norm());
          out.overall.max_angle = std::max(out.overall.max_angle, ang);
        } else {
          const double e = (local - jd.mean_offset).norm();
          const double ea = Eigen::AngleAxisd(Matrix3d(rmean[i].transpose() * rel)).angle();
          jd.position_after_constant += e;
          jd.angle_after_constant += ea;
          rp += e, ra += ea;
        }
      }
    }
    if (count == 0.0) throw Error("compare: no frame to compare");
    const double per_joint = count / static_cast<double>(nj);
    for (std::size_t i = 0; i < nj; ++i) {
      JointDifference& jd = out.joints[i];
      if (pass == 0) {
        jd.joint = skeleton_a.joint(ja[i]).name;
        jd.mean_offset /= per_joint;
        jd.mean_position /= per_joint;
        jd.mean_angle /= per_joint;
        // The rotation nearest the mean of the relative rotations (SVD projection).
        rmean[i] = nearest_rotation(rsum[i]);
        jd.constant_angle = Eigen::AngleAxisd(rmean[i]).angle();
      } else {
        jd.position_after_constant /= per_joint;
        jd.angle_after_constant /= per_joint;
      }
    }
  }
  out.overall.mean_position = sp / count;
  out.overall.mean_angle = sa / count;
  out.position_after_constant = rp / count;
  out.angle_after_constant = ra / count;
  return out;
}

}  // namespace kinrepair
