// A subject built from the take's markers alone (see calibrate/auto_subject.h).
#include "kinrepair/calibrate/auto_subject.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <cctype>
#include <numbers>
#include <set>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "kinrepair/core/label_swaps.h"
#include "kinrepair/core/error.h"
#include "kinrepair/core/rigid_fit.h"
#include "kinrepair/skeleton/euler.h"

namespace kinrepair {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Pose {
  Matrix3d R = Matrix3d::Identity();
  Vector3d t = Vector3d::Zero();
  bool ok = false;
  Vector3d to_local(const Vector3d& x) const { return R.transpose() * (x - t); }
  Vector3d to_lab(const Vector3d& p) const { return R * p + t; }
};

// Rigid fit y ~ R p + t over n point pairs (fit_rigid, core/rigid_fit.h); returns the RMS residual.
double kabsch(const Vector3d* p, const Vector3d* y, int n, Pose& out) {
  const RigidFit fit = fit_rigid(n, p, y);
  out.R = fit.rotation;
  out.t = fit.translation;
  double ss = 0.0;
  for (int i = 0; i < n; ++i) ss += (out.R * p[i] + out.t - y[i]).squaredNorm();
  out.ok = true;
  return std::sqrt(ss / n);
}

// The value at fraction q (0..1) of a sample (partially sorts it).
double quantile(std::vector<double>& v, double q) {
  if (v.empty()) return 0.0;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// RMS distance of points from their best-fit line (0 for fewer than 2 points).
double distance_from_line(const std::vector<Vector3d>& pts) {
  if (pts.size() < 2) return 0.0;
  Vector3d c = Vector3d::Zero();
  for (const auto& p : pts) c += p;
  c /= static_cast<double>(pts.size());
  Matrix3d cov = Matrix3d::Zero();
  for (const auto& p : pts) cov += (p - c) * (p - c).transpose();
  Eigen::SelfAdjointEigenSolver<Matrix3d> es(cov);
  return std::sqrt(std::max(0.0, es.eigenvalues()(0) + es.eigenvalues()(1)) / static_cast<double>(pts.size()));
}

// The sampled take: positions of the used markers at the sampled frames.
struct Sample {
  int frames = 0, markers = 0;
  std::vector<Vector3d> x;          // frames x markers
  std::vector<std::uint8_t> valid;  // frames x markers
  bool seen(int s, int k) const { return valid[static_cast<std::size_t>(s) * markers + k] != 0; }
  const Vector3d& at(int s, int k) const { return x[static_cast<std::size_t>(s) * markers + k]; }
};

// A group of markers that moves as one, and the segment it becomes.
struct Group {
  std::vector<int> markers;  // used-marker indices
  int parent = -1;           // group index of the parent segment (-1: root or not attached)
  bool attached = false;
  bool posed = false;                        // has a pose per frame (can be a parent)
  // Points carried by other segments, after the markers in the shape: its joint centre (carried by the
  // parent) and, for a lone marker that links two segments, its child's joint centre. (group, position
  // in that group's shape frame)
  std::vector<std::pair<int, Vector3d>> extra;
  std::string kind;                          // root, ball, hinge, swing, free
  Vector3d centre_in_parent = Vector3d::Zero();  // joint centre in the parent's shape frame
  Vector3d origin = Vector3d::Zero();            // its joint's origin in its own shape frame
  double joint_rms = 0.0;
  std::vector<Vector3d> shape;  // points (markers, then the centre point) in the shape frame
  std::vector<Pose> poses;      // per sampled frame
  double coverage = 0.0;
};

// Trajectory of a group's points over the sampled frames (the centre point through its parent).
struct PointTracks {
  int n = 0;
  std::vector<std::optional<Vector3d>> at;  // frames x points
};

PointTracks tracks_of(const Sample& s, const Group& g, const std::vector<Group>& groups) {
  // (groups: the carriers of g.extra; empty when it has none)
  PointTracks tr;
  tr.n = static_cast<int>(g.markers.size() + g.extra.size());
  tr.at.resize(static_cast<std::size_t>(s.frames) * tr.n);
  for (int f = 0; f < s.frames; ++f) {
    for (std::size_t i = 0; i < g.markers.size(); ++i)
      if (s.seen(f, g.markers[i])) tr.at[static_cast<std::size_t>(f) * tr.n + i] = s.at(f, g.markers[i]);
    for (std::size_t e = 0; e < g.extra.size(); ++e) {
      const Pose& cp = groups[static_cast<std::size_t>(g.extra[e].first)].poses[static_cast<std::size_t>(f)];
      if (cp.ok) tr.at[static_cast<std::size_t>(f) * tr.n + g.markers.size() + e] = cp.to_lab(g.extra[e].second);
    }
  }
  return tr;
}

// Mean shape (generalised Procrustes) and per-frame poses of a set of point tracks. Poses need 3 seen
// points with a known shape and a fit within max_rms. Returns false when no frame can be posed.
bool fit_shape(const PointTracks& tr, int frames, double max_rms, std::vector<Vector3d>& shape,
               std::vector<Pose>& poses) {
  const int n = tr.n;
  auto pt = [&](int f, int i) -> const std::optional<Vector3d>& { return tr.at[static_cast<std::size_t>(f) * n + i]; };
  // Start from the frame that sees the most points.
  int best = -1, best_seen = 0;
  for (int f = 0; f < frames; ++f) {
    int seen = 0;
    for (int i = 0; i < n; ++i) seen += pt(f, i).has_value();
    if (seen > best_seen) best = f, best_seen = seen;
  }
  if (best_seen < 3) return false;
  std::vector<std::uint8_t> known(static_cast<std::size_t>(n), 0);
  shape.assign(static_cast<std::size_t>(n), Vector3d::Zero());
  Vector3d c = Vector3d::Zero();
  for (int i = 0; i < n; ++i)
    if (pt(best, i)) c += *pt(best, i);
  c /= best_seen;
  for (int i = 0; i < n; ++i)
    if (pt(best, i)) shape[static_cast<std::size_t>(i)] = *pt(best, i) - c, known[static_cast<std::size_t>(i)] = 1;
  poses.assign(static_cast<std::size_t>(frames), Pose{});
  std::vector<Vector3d> p, y;
  for (int round = 0; round < 4; ++round) {
    std::vector<Vector3d> sum(static_cast<std::size_t>(n), Vector3d::Zero());
    std::vector<int> count(static_cast<std::size_t>(n), 0);
    int posed = 0;
    for (int f = 0; f < frames; ++f) {
      p.clear();
      y.clear();
      for (int i = 0; i < n; ++i)
        if (known[static_cast<std::size_t>(i)] && pt(f, i)) p.push_back(shape[static_cast<std::size_t>(i)]), y.push_back(*pt(f, i));
      Pose& pose = poses[static_cast<std::size_t>(f)];
      pose.ok = false;
      if (p.size() < 3) continue;
      if (kabsch(p.data(), y.data(), static_cast<int>(p.size()), pose) > max_rms) {
        pose.ok = false;
        continue;
      }
      ++posed;
      // A spike or a swapped marker in a frame that still fits must not move the mean shape.
      for (int i = 0; i < n; ++i) {
        if (!pt(f, i)) continue;
        const Vector3d local = pose.to_local(*pt(f, i));
        if (known[static_cast<std::size_t>(i)] && (local - shape[static_cast<std::size_t>(i)]).norm() > 2.0 * max_rms) continue;
        sum[static_cast<std::size_t>(i)] += local, ++count[static_cast<std::size_t>(i)];
      }
    }
    if (posed == 0) return false;
    for (int i = 0; i < n; ++i)
      if (count[static_cast<std::size_t>(i)] > 0)
        shape[static_cast<std::size_t>(i)] = sum[static_cast<std::size_t>(i)] / count[static_cast<std::size_t>(i)],
        known[static_cast<std::size_t>(i)] = 1;
  }
  // Final poses with the final shape.
  for (int f = 0; f < frames; ++f) {
    p.clear();
    y.clear();
    for (int i = 0; i < n; ++i)
      if (known[static_cast<std::size_t>(i)] && pt(f, i)) p.push_back(shape[static_cast<std::size_t>(i)]), y.push_back(*pt(f, i));
    Pose& pose = poses[static_cast<std::size_t>(f)];
    pose.ok = p.size() >= 3 && kabsch(p.data(), y.data(), static_cast<int>(p.size()), pose) <= max_rms;
  }
  return std::all_of(known.begin(), known.end(), [](std::uint8_t k) { return k != 0; });
}

// Local positions of a group's markers in a posed segment's frame over the frames where both are seen.
struct LocalTracks {
  std::vector<std::vector<Vector3d>> per_marker;
  std::vector<std::vector<int>> frames;
};

LocalTracks local_tracks(const Sample& s, const Group& child, const Group& parent) {
  LocalTracks lt;
  lt.per_marker.resize(child.markers.size());
  lt.frames.resize(child.markers.size());
  for (int f = 0; f < s.frames; ++f) {
    const Pose& pp = parent.poses[static_cast<std::size_t>(f)];
    if (!pp.ok) continue;
    for (std::size_t i = 0; i < child.markers.size(); ++i)
      if (s.seen(f, child.markers[i])) lt.per_marker[i].push_back(pp.to_local(s.at(f, child.markers[i]))), lt.frames[i].push_back(f);
  }
  return lt;
}

// RMS of local positions about their medians without the worst 10 % (how rigidly the markers ride on
// the segment, blind to the spikes and swaps of a broken take).
double local_spread(const LocalTracks& lt) {
  double ss = 0.0;
  std::size_t n = 0;
  for (const auto& v : lt.per_marker) {
    if (v.empty()) continue;
    Vector3d m;
    for (int a = 0; a < 3; ++a) {
      std::vector<double> c;
      c.reserve(v.size());
      for (const auto& p : v) c.push_back(p(a));
      m(a) = quantile(c, 0.5);
    }
    std::vector<double> d;
    d.reserve(v.size());
    for (const auto& p : v) d.push_back((p - m).norm());
    std::vector<double> sorted = d;
    const double cut = quantile(sorted, 0.9);
    for (double x : d)
      if (x <= cut) ss += x * x, ++n;
  }
  return n ? std::sqrt(ss / static_cast<double>(n)) : kInf;
}

struct CentreFit {
  Vector3d centre = Vector3d::Zero();
  double rms = kInf;
};

// Functional joint centre: the point of the parent's frame about which every child marker keeps its
// distance. Algebraic sphere fit with one shared centre, |y - c|^2 = r_k^2 rewritten linearly as
// 2 y.c + (r_k^2 - |c|^2) = |y|^2, solved about a prior point c0 with a small ridge so that a hinge
// (markers on circles: the centre anywhere on the axis) gives the axis point nearest c0; then two
// reweighted passes that give less weight to samples far off their sphere (swaps, spikes). The fit's
// figure is the RMS of |y - c| - r_k after trimming the worst 5 % of samples.
CentreFit fit_centre(const LocalTracks& lt, const Vector3d& c0, int min_samples) {
  CentreFit out;
  const int k = static_cast<int>(lt.per_marker.size());
  int total = 0;
  for (const auto& v : lt.per_marker) total += static_cast<int>(v.size());
  if (total < min_samples) return out;
  const int nu = 3 + k;
  Eigen::MatrixXd ata = Eigen::MatrixXd::Zero(nu, nu);
  Eigen::VectorXd atb = Eigen::VectorXd::Zero(nu);
  Vector3d c = c0;
  std::vector<double> radius(static_cast<std::size_t>(k), 0.0);
  double scale = kInf;  // residual scale of the reweighting, metres
  for (int pass = 0; pass < 3; ++pass) {
    ata.setZero();
    atb.setZero();
    for (int m = 0; m < k; ++m) {
      for (const Vector3d& y0 : lt.per_marker[static_cast<std::size_t>(m)]) {
        const Vector3d y = y0 - c0;
        double w = 1.0;
        if (pass > 0) {
          const double r = (y0 - c).norm() - radius[static_cast<std::size_t>(m)];
          w = 1.0 / (1.0 + (r * r) / (scale * scale));
        }
        // The row is [2 y, e_m]: accumulated block by block (no temporary per sample).
        const double yy = y.squaredNorm();
        ata.topLeftCorner<3, 3>().noalias() += (4.0 * w) * y * y.transpose();
        ata.block<3, 1>(0, 3 + m) += (2.0 * w) * y;
        ata(3 + m, 3 + m) += w;
        atb.head<3>() += (2.0 * w * yy) * y;
        atb(3 + m) += w * yy;
      }
    }
    const double ridge = 1e-3 * ata.topLeftCorner<3, 3>().trace() / 3.0 + 1e-12;
    ata.topLeftCorner<3, 3>() += ridge * Matrix3d::Identity();
    ata.bottomLeftCorner(k, 3) = ata.topRightCorner(3, k).transpose();
    const Eigen::VectorXd z = ata.ldlt().solve(atb);
    c = c0 + z.head<3>();
    // Radii and residuals about this centre.
    std::vector<double> res;
    res.reserve(static_cast<std::size_t>(total));
    for (int m = 0; m < k; ++m) {
      std::vector<double> d;
      for (const Vector3d& y0 : lt.per_marker[static_cast<std::size_t>(m)]) d.push_back((y0 - c).norm());
      if (d.empty()) continue;
      radius[static_cast<std::size_t>(m)] = quantile(d, 0.5);
      for (const Vector3d& y0 : lt.per_marker[static_cast<std::size_t>(m)])
        res.push_back(std::abs((y0 - c).norm() - radius[static_cast<std::size_t>(m)]));
    }
    std::vector<double> sorted = res;
    const double cut = quantile(sorted, 0.95);
    double ss = 0.0;
    int n = 0;
    for (double r : res)
      if (r <= cut) ss += r * r, ++n;
    out.rms = n ? std::sqrt(ss / n) : kInf;
    scale = std::max(out.rms, 1e-3);
  }
  out.centre = c;
  return out;
}

// The Lie-algebra vector of a rotation (axis * angle).
Vector3d log_rotation(const Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.axis() * aa.angle();
}

// A joint's name from its markers: their common prefix when they share one of 3+ characters (a cluster
// R_THIGH_1..4 gives "R_THIGH"), else the first two labels ("LFHD_RFHD"); characters other than letters
// and digits become '_' (BVH names are single words); unique among `used`.
std::string joint_name_for(const std::vector<std::string>& labels, const Group& g, std::set<std::string>& used) {
  std::vector<std::string> ls;
  for (int m : g.markers) {
    std::string l(strip_subject_prefix(labels[static_cast<std::size_t>(m)]));
    for (char& ch : l)
      if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
    ls.push_back(l);
  }
  std::string name;
  if (ls.size() >= 2) {
    std::size_t n = ls[0].size();
    for (const auto& l : ls) {
      std::size_t k = 0;
      while (k < n && k < l.size() && l[k] == ls[0][k]) ++k;
      n = k;
    }
    name = ls[0].substr(0, n);
    while (!name.empty() && (name.back() == '_' || std::isdigit(static_cast<unsigned char>(name.back())))) name.pop_back();
    if (name.size() < 3) name = ls[0] + "_" + ls[1];
  } else if (!ls.empty()) {
    name = ls[0];
  }
  if (name.empty()) name = "segment";
  std::string unique = name;
  for (int k = 2; used.count(unique); ++k) unique = fmt::format("{}_{}", name, k);
  used.insert(unique);
  return unique;
}

}  // namespace

void AutoSubjectOptions::validate() const {
  auto bad = [](const std::string& what) { throw Error("auto subject options: " + what); };
  if (sample_frames < 10) bad(fmt::format("sample_frames must be >= 10, got {}", sample_frames));
  if (!(min_visible_fraction >= 0 && min_visible_fraction <= 1))
    bad(fmt::format("min_visible_fraction must be in [0, 1], got {}", min_visible_fraction));
  if (min_pair_frames < 3) bad(fmt::format("min_pair_frames must be >= 3, got {}", min_pair_frames));
  for (auto [v, n] : {std::pair{rigid_spread, "rigid_spread"}, {pose_max_rms, "pose_max_rms"},
                      {max_joint_rms, "max_joint_rms"}, {max_joint_reach, "max_joint_reach"}, {min_bone_length, "min_bone_length"}, {max_pair_spread_factor, "max_pair_spread_factor"}, {max_marker_rms, "max_marker_rms"}, {min_shape_width, "min_shape_width"}, {reach_penalty, "reach_penalty"},
                      {min_axis_spread, "min_axis_spread"}, {rigid_attach_rms, "rigid_attach_rms"}})
    if (!(std::isfinite(v) && v > 0)) bad(fmt::format("{} must be finite and > 0, got {}", n, v));
  if (!std::isfinite(limit_margin)) bad("limit_margin must be finite");
}

std::string AutoSubjectReport::to_text() const {
  std::string out = fmt::format("automatic subject: {} segments from {} sampled frames, rigid-model RMS {:.1f} mm, "
                                "{:.2f} s\n",
                                segments.size(), sampled_frames, 1e3 * marker_rms, seconds);
  std::size_t w = 7;
  for (const auto& s : segments) w = std::max(w, s.joint.size());
  out += fmt::format("  {:<{}} {:<{}} {:<6} {:>6} {:>6} {:>10}  markers\n", "segment", w, "parent", w, "joint", "fit mm",
                     "posed", "turns deg");
  for (const auto& s : segments) {
    std::string markers;
    for (std::size_t i = 0; i < s.markers.size(); ++i) markers += (i ? " " : "") + s.markers[i];
    const double d = 180.0 / std::numbers::pi;
    const std::string turns = s.rotation_spread[0] > 0 ? fmt::format("{:.0f}/{:.0f}/{:.0f}", d * s.rotation_spread[0],
                                                                     d * s.rotation_spread[1], d * s.rotation_spread[2])
                                                       : "-";
    out += fmt::format("  {:<{}} {:<{}} {:<6} {:>6.1f} {:>5.0f}% {:>10}  {}\n", s.joint, w, s.parent.empty() ? "-" : s.parent, w,
                       s.kind, 1e3 * s.joint_rms, 100.0 * s.pose_coverage, turns, markers);
  }
  for (const auto& r : rigid) out += "  rigid: " + r + "\n";
  for (const auto& l : left_out) out += "  left out: " + l + "\n";
  return out;
}

AutoSubject build_auto_subject(const MarkerTake& input, const AutoSubjectOptions& options) {
  options.validate();
  const auto t_start = std::chrono::steady_clock::now();
  // Label swaps that the markers' paths show (find_path_swaps) are undone first: the percentiles of
  // step 1 ignore a swap of a few percent of the frames, but one of a quarter of a short take splits a
  // cluster in two (a Qualisys thigh, 179 of 672 frames).
  MarkerTake unswapped;
  const MarkerTake* source = &input;
  if (options.undo_path_swaps && input.num_frames() > 2) {
    std::vector<int> all(static_cast<std::size_t>(input.num_markers()));
    std::iota(all.begin(), all.end(), 0);
    const std::vector<PathSwap> spans = find_path_swaps(input, all, input.rate);
    if (!spans.empty()) {
      unswapped = input;
      for (const PathSwap& sw : spans)
        for (int f = sw.first; f <= sw.last; ++f) {
          std::swap(unswapped.position(f, sw.a), unswapped.position(f, sw.b));
          const bool va = unswapped.valid(f, sw.a), vb = unswapped.valid(f, sw.b);
          unswapped.set_valid(f, sw.a, vb);
          unswapped.set_valid(f, sw.b, va);
        }
      source = &unswapped;
    }
  }
  const MarkerTake& take = *source;
  AutoSubject result;
  AutoSubjectReport& report = result.report;
  if (take.num_frames() == 0 || take.num_markers() == 0) throw Error("automatic subject: the take has no frames or markers");
  if (take.num_frames() < options.min_pair_frames)
    throw Error(fmt::format("automatic subject: the take has {} frames; at least {} are needed to see how its markers "
                            "move together",
                            take.num_frames(), options.min_pair_frames));

  // The sampled frames: evenly spaced, at most sample_frames.
  const int nf = take.num_frames();
  const int ns = std::min(nf, options.sample_frames);
  std::vector<int> frames(static_cast<std::size_t>(ns));
  for (int s = 0; s < ns; ++s) frames[static_cast<std::size_t>(s)] = static_cast<int>((static_cast<long long>(s) * nf) / ns);
  report.sampled_frames = ns;

  // Markers seen often enough; of several with one label (subject prefix stripped: the layout's label),
  // the one seen most (the first on ties).
  std::vector<int> column;  // used marker -> take column
  const int min_seen = std::max(options.min_pair_frames, static_cast<int>(std::ceil(options.min_visible_fraction * ns)));
  std::vector<int> seen_count(static_cast<std::size_t>(take.num_markers()), 0);
  for (int m = 0; m < take.num_markers(); ++m)
    for (int f : frames) seen_count[static_cast<std::size_t>(m)] += take.valid(f, m);
  for (int m = 0; m < take.num_markers(); ++m) {
    const int seen = seen_count[static_cast<std::size_t>(m)];
    const std::string_view label = strip_subject_prefix(take.labels[static_cast<std::size_t>(m)]);
    int better = -1;
    for (int o = 0; o < take.num_markers() && better < 0; ++o)
      if (o != m && strip_subject_prefix(take.labels[static_cast<std::size_t>(o)]) == label &&
          (seen_count[static_cast<std::size_t>(o)] > seen || (seen_count[static_cast<std::size_t>(o)] == seen && o < m)))
        better = o;
    if (better >= 0) {
      report.left_out.push_back(fmt::format("{} (point {}): the label is also point {}, seen more", take.labels[static_cast<std::size_t>(m)],
                                            m + 1, better + 1));
      continue;
    }
    if (label.empty()) {
      report.left_out.push_back(fmt::format("point {}: no label", m + 1));
      continue;
    }
    if (seen >= min_seen) {
      column.push_back(m);
    } else {
      report.left_out.push_back(fmt::format("{}: seen in {:.0f}% of the sampled frames", take.labels[static_cast<std::size_t>(m)],
                                            100.0 * seen / ns));
    }
  }
  const int k = static_cast<int>(column.size());
  std::vector<std::string> labels;
  for (int c : column) labels.push_back(take.labels[static_cast<std::size_t>(c)]);
  Sample smp;
  smp.frames = ns;
  smp.markers = k;
  smp.x.resize(static_cast<std::size_t>(ns) * k);
  smp.valid.resize(static_cast<std::size_t>(ns) * k);
  for (int s = 0; s < ns; ++s)
    for (int i = 0; i < k; ++i) {
      const int f = frames[static_cast<std::size_t>(s)], c = column[static_cast<std::size_t>(i)];
      smp.valid[static_cast<std::size_t>(s) * k + i] = take.valid(f, c) ? 1 : 0;
      if (take.valid(f, c)) smp.x[static_cast<std::size_t>(s) * k + i] = take.position(f, c);
    }
  if (k < 3)
    throw Error(fmt::format("automatic subject: only {} markers are seen often enough (at least 3 are needed for one "
                            "rigid segment)",
                            k));

  // 1. Distance spreads of every pair, then complete-linkage clustering.
  Eigen::MatrixXd spread = Eigen::MatrixXd::Constant(k, k, kInf);
  {
    std::vector<double> d;
    d.reserve(static_cast<std::size_t>(ns));
    for (int i = 0; i < k; ++i) {
      spread(i, i) = 0.0;
      for (int j = i + 1; j < k; ++j) {
        d.clear();
        for (int s = 0; s < ns; ++s)
          if (smp.seen(s, i) && smp.seen(s, j)) d.push_back((smp.at(s, i) - smp.at(s, j)).norm());
        if (static_cast<int>(d.size()) < options.min_pair_frames) continue;
        const double lo = quantile(d, 0.1), hi = quantile(d, 0.9);
        spread(i, j) = spread(j, i) = hi - lo;
      }
    }
  }
  std::vector<std::vector<int>> clusters;
  for (int i = 0; i < k; ++i) clusters.push_back({i});
  for (;;) {
    double best = kInf;
    std::size_t ba = 0, bb = 0;
    for (std::size_t a = 0; a < clusters.size(); ++a)
      for (std::size_t b = a + 1; b < clusters.size(); ++b) {
        // Average linkage: soft tissue moves some pairs of one bone more than others (a pelvis's back
        // markers), and one such pair must not split the group; the largest pair spread is bounded too.
        double sum = 0.0, worst = 0.0;
        for (int i : clusters[a])
          for (int j : clusters[b]) sum += spread(i, j), worst = std::max(worst, spread(i, j));
        double link = sum / static_cast<double>(clusters[a].size() * clusters[b].size());
        if (!(worst <= options.max_pair_spread_factor * options.rigid_spread)) link = kInf;
        if (link < best) best = link, ba = a, bb = b;
      }
    if (!(best <= options.rigid_spread)) break;
    clusters[ba].insert(clusters[ba].end(), clusters[bb].begin(), clusters[bb].end());
    std::sort(clusters[ba].begin(), clusters[ba].end());
    clusters.erase(clusters.begin() + static_cast<std::ptrdiff_t>(bb));
  }

  // Distances alone cannot tell a stiff joint from soft tissue (a wrist held straight spreads less than
  // a pelvis's skin markers), so each group of 3+ is fitted as a rigid body and loses, one at a time,
  // the marker that fits it worst while that marker's RMS is above max_marker_rms.
  for (std::size_t c = 0; c < clusters.size(); ++c) {
    while (clusters[c].size() >= 3) {
      Group g;
      g.markers = clusters[c];
      const PointTracks tr = tracks_of(smp, g, {});
      std::vector<Vector3d> shape;
      std::vector<Pose> poses;
      if (!fit_shape(tr, ns, 4.0 * options.pose_max_rms, shape, poses)) break;
      // Per marker, the RMS of its residuals without the worst 5 % (the spikes and swaps of a broken take;
      // not more, or a wrist that bends in a tenth of the take would pass as rigid).
      std::vector<std::vector<double>> res(g.markers.size());
      for (int f = 0; f < ns; ++f) {
        if (!poses[static_cast<std::size_t>(f)].ok) continue;
        for (std::size_t i = 0; i < g.markers.size(); ++i)
          if (smp.seen(f, g.markers[i]))
            res[i].push_back((poses[static_cast<std::size_t>(f)].to_lab(shape[i]) - smp.at(f, g.markers[i])).norm());
      }
      std::size_t worst = 0;
      double worst_rms = -1.0;
      for (std::size_t i = 0; i < g.markers.size(); ++i) {
        double ss = 0.0;
        int n = 0;
        if (!res[i].empty()) {
          std::vector<double> sorted = res[i];
          const double cut = quantile(sorted, 0.95);
          for (double r : res[i])
            if (r <= cut) ss += r * r, ++n;
        }
        const double rms = n ? std::sqrt(ss / n) : 0.0;
        if (rms > worst_rms) worst_rms = rms, worst = i;
      }
      if (worst_rms <= options.max_marker_rms) break;
      clusters.push_back({clusters[c][worst]});
      clusters[c].erase(clusters[c].begin() + static_cast<std::ptrdiff_t>(worst));
    }
  }

  // A marker on a joint's axis (an elbow's lateral epicondyle) keeps its distances to both bones and
  // joins the larger group; the bone on the other side may then be left with one marker, which cannot
  // be posed (a swing joint that predicts nothing while it is hidden), and the larger group hangs from
  // the joint above it as if the axis did not bend. With share_axis_markers, a lone marker that keeps
  // its distance to a marker of a group of 4+ (within rigid_spread) takes that marker, the nearest in
  // spread: three stay to pose the group, and the lone one becomes a pair posed with its joint centre.
  if (options.share_axis_markers) {
    for (std::size_t c = 0; c < clusters.size(); ++c) {
      if (clusters[c].size() != 1) continue;
      const int lone = clusters[c][0];
      double best = options.rigid_spread;
      std::size_t from = clusters.size();
      int taken = -1;
      for (std::size_t g = 0; g < clusters.size(); ++g) {
        if (clusters[g].size() < 4) continue;
        for (int q : clusters[g])
          if (spread(lone, q) <= best) best = spread(lone, q), from = g, taken = q;
      }
      if (taken < 0) continue;
      clusters[from].erase(std::find(clusters[from].begin(), clusters[from].end(), taken));
      clusters[c].push_back(taken);
      std::sort(clusters[c].begin(), clusters[c].end());
    }
  }

  // 2. Groups; those of 3+ markers that are not collinear are posed on their own.
  std::vector<Group> groups;
  for (auto& c : clusters) {
    Group g;
    g.markers = c;
    groups.push_back(std::move(g));
  }
  auto pose_group = [&](Group& g) {
    const PointTracks tr = tracks_of(smp, g, groups);
    if (tr.n < 3) return false;
    std::vector<Vector3d> shape;
    std::vector<Pose> poses;
    if (!fit_shape(tr, ns, options.pose_max_rms, shape, poses)) return false;
    int ok = 0;
    for (const auto& p : poses) ok += p.ok;
    // Collinear points leave the rotation about their line unknown.
    if (distance_from_line(shape) < options.min_shape_width) return false;
    if (ok < options.min_pair_frames) return false;
    g.shape = std::move(shape);
    g.poses = std::move(poses);
    g.posed = true;
    g.coverage = static_cast<double>(ok) / ns;
    return true;
  };
  for (auto& g : groups)
    if (g.markers.size() >= 3) pose_group(g);

  // The root: among the posed groups covering at least 80 % of the best coverage, the nearest to the
  // markers' centroid (median over frames).
  int root = -1;
  {
    double best_cov = 0.0;
    for (const auto& g : groups)
      if (g.posed) best_cov = std::max(best_cov, g.coverage);
    if (best_cov == 0.0) {
      std::string tight;
      for (const auto& c : clusters)
        if (c.size() >= 2) {
          std::string names;
          for (int i : c) names += (names.empty() ? "" : " ") + labels[static_cast<std::size_t>(i)];
          tight += (tight.empty() ? "" : "; ") + names;
        }
      throw Error(fmt::format("automatic subject: no rigid group of 3 markers that are not collinear among the {} usable "
                              "markers (markers whose distances stay within {:.0f} mm: {})",
                              k, 1e3 * options.rigid_spread, tight.empty() ? "none" : tight));
    }
    // Among the best-covered groups with the most markers (at most 4 asked for), the one nearest the
    // markers' centroid (median over frames): the pelvis or trunk of a body, not a wrist near the hip.
    const std::size_t most = 3;
    double best_d = kInf;
    for (std::size_t gi = 0; gi < groups.size(); ++gi) {
      const Group& g = groups[gi];
      if (!g.posed || g.coverage < 0.8 * best_cov || g.markers.size() < most) continue;
      std::vector<double> d;
      for (int s = 0; s < ns; ++s) {
        if (!g.poses[static_cast<std::size_t>(s)].ok) continue;
        Vector3d all = Vector3d::Zero(), own = Vector3d::Zero();
        int n = 0, no = 0;
        for (int i = 0; i < k; ++i)
          if (smp.seen(s, i)) all += smp.at(s, i), ++n;
        for (int i : g.markers)
          if (smp.seen(s, i)) own += smp.at(s, i), ++no;
        d.push_back((own / no - all / n).norm());
      }
      const double med = quantile(d, 0.5);
      if (med < best_d) best_d = med, root = static_cast<int>(gi);
    }
  }
  Group& rg = groups[static_cast<std::size_t>(root)];
  rg.attached = true;
  rg.kind = "root";
  {
    Vector3d c = Vector3d::Zero();
    for (const auto& p : rg.shape) c += p;
    rg.origin = c / static_cast<double>(rg.shape.size());
  }

  // 3. Prim's tree: attach, one at a time, the unattached group that fits a posed segment best.
  struct Candidate {
    double cost = kInf;
    double rms = kInf;  // the centre fit's RMS (cost adds the reach penalty)
    bool rigid = false;
    Vector3d centre = Vector3d::Zero();
  };
  int ng = static_cast<int>(groups.size());
  std::vector<std::vector<Candidate>> cand(static_cast<std::size_t>(ng), std::vector<Candidate>(static_cast<std::size_t>(ng)));
  auto evaluate = [&](int child, int parent) {
    const Group& c = groups[static_cast<std::size_t>(child)];
    const Group& p = groups[static_cast<std::size_t>(parent)];
    Candidate out;
    // Neighbours only: a joint links segments whose nearest markers are within max_joint_reach of each
    // other (median over the frames), so that a foot never hangs from a hand that happened to move alike.
    {
      std::vector<double> gap;
      for (int f = 0; f < ns; ++f) {
        double d = kInf;
        for (int i : c.markers)
          for (int j : p.markers)
            if (smp.seen(f, i) && smp.seen(f, j)) d = std::min(d, (smp.at(f, i) - smp.at(f, j)).norm());
        if (d < kInf) gap.push_back(d);
      }
      if (gap.empty() || quantile(gap, 0.5) > options.max_joint_reach) return out;
    }
    const LocalTracks lt = local_tracks(smp, c, p);
    int samples = 0;
    for (const auto& v : lt.per_marker) samples += static_cast<int>(v.size());
    if (samples < options.min_pair_frames) return out;
    // Markers that ride on the segment without a joint (lone markers and pairs only: a group of 3+
    // that rode on it would have been clustered with it).
    if (c.markers.size() <= 2) {
      const double sp = local_spread(lt);
      if (sp <= options.rigid_attach_rms) {
        out.cost = sp;
        out.rigid = true;
        return out;
      }
    }
    // Prior point: midway between the two groups' local centroids.
    Vector3d cc = Vector3d::Zero();
    int n = 0;
    for (const auto& v : lt.per_marker)
      for (const auto& y : v) cc += y, ++n;
    cc /= n;
    Vector3d pc = Vector3d::Zero();
    for (const auto& q : p.shape) pc += q;
    pc /= static_cast<double>(p.shape.size());
    const CentreFit fit = fit_centre(lt, 0.5 * (cc + pc), options.min_pair_frames);
    if (!(fit.rms <= options.max_joint_rms)) return out;
    // The centre must lie near both segments.
    double dp = kInf, dc = kInf;
    for (const auto& q : p.shape) dp = std::min(dp, (q - fit.centre).norm());
    for (const auto& v : lt.per_marker)
      if (!v.empty()) {
        Vector3d m = Vector3d::Zero();
        for (const auto& y : v) m += y;
        dc = std::min(dc, (m / static_cast<double>(v.size()) - fit.centre).norm());
      }
    if (dp > options.max_joint_reach || dc > options.max_joint_reach) return out;
    // A centre on the parent's own joint means the child turns with the parent's parent (a sibling of
    // the parent, or its parent's other child), not about a joint of this segment.
    if (p.kind != "root" && (fit.centre - p.origin).norm() < options.min_bone_length) return out;
    // A joint far from the child's markers explains its motion by a long lever: prefer the near one.
    out.cost = fit.rms + options.reach_penalty * dc;
    out.rms = fit.rms;
    out.centre = fit.centre;
    return out;
  };
  std::vector<int> parents = {root};
  for (int g = 0; g < ng; ++g)
    if (g != root) cand[static_cast<std::size_t>(g)][static_cast<std::size_t>(root)] = evaluate(g, root);
  // A new parent: candidates of every unattached group against it.
  auto add_parent = [&](int p) {
    parents.push_back(p);
    for (int o = 0; o < ng; ++o)
      if (!groups[static_cast<std::size_t>(o)].attached) cand[static_cast<std::size_t>(o)][static_cast<std::size_t>(p)] = evaluate(o, p);
  };
  // The joint origin of a posed child in its own frame: the centre carried by the parent, averaged.
  auto joint_origin = [&](Group& g) {
    const Group& pg = groups[static_cast<std::size_t>(g.parent)];
    Vector3d sum = Vector3d::Zero();
    int n = 0;
    for (int s = 0; s < ns; ++s) {
      const Pose &pp = pg.poses[static_cast<std::size_t>(s)], &pc = g.poses[static_cast<std::size_t>(s)];
      if (pp.ok && pc.ok) sum += pc.to_local(pp.to_lab(g.centre_in_parent)), ++n;
    }
    g.origin = n ? Vector3d(sum / n) : Vector3d::Zero();
  };
  // Attaches g to parent p by a joint at `centre` (p's frame): posed with the centre as an extra point
  // (a pair then has three), or on its own markers when that spoils the fits, or a swing joint.
  auto attach = [&](int gi, int p, const Vector3d& centre, double rms) {
    Group& g = groups[static_cast<std::size_t>(gi)];
    g.attached = true;
    g.parent = p;
    g.joint_rms = rms;
    g.centre_in_parent = centre;
    g.extra.insert(g.extra.begin(), {p, centre});
    g.posed = false;
    bool posed = pose_group(g);
    if (!posed && g.markers.size() >= 3) {
      g.extra.erase(g.extra.begin());
      posed = pose_group(g);
    }
    if (posed) {
      g.kind = "ball";
      joint_origin(g);
      add_parent(gi);
    } else if (g.markers.size() == 2) {
      // A pair that cannot be posed with its centre: two lone markers, each attached on its own.
      Group other;
      other.markers = {g.markers[1]};
      g.markers.resize(1);
      g.extra.clear();
      g.attached = false;
      g.parent = -1;
      groups.push_back(std::move(other));
      ++ng;
      for (auto& row : cand) row.emplace_back();
      cand.emplace_back(static_cast<std::size_t>(ng));
      for (int q : parents) {
        cand[static_cast<std::size_t>(gi)][static_cast<std::size_t>(q)] = evaluate(gi, q);
        cand[static_cast<std::size_t>(ng - 1)][static_cast<std::size_t>(q)] = evaluate(ng - 1, q);
      }
    } else {
      g.kind = "swing";
      g.extra.clear();
    }
  };
  // Prim: the unattached group that fits an attached segment best, one at a time. Groups of two or
  // more first (they can become parents); lone markers after them, so that each goes to the best of
  // all segments rather than the first one that fits.
  auto grow = [&]() {
    for (int pass = 0; pass < 2; ++pass)
      for (;;) {
        double best = kInf;
        int bc = -1, bp = -1;
        for (int g = 0; g < ng; ++g) {
          if (groups[static_cast<std::size_t>(g)].attached) continue;
          if (pass == 0 && groups[static_cast<std::size_t>(g)].markers.size() < 2) continue;
          for (int p : parents) {
            const Candidate& cd = cand[static_cast<std::size_t>(g)][static_cast<std::size_t>(p)];
            if (cd.cost < best) best = cd.cost, bc = g, bp = p;
          }
        }
        if (bc < 0) break;
        const Candidate cd = cand[static_cast<std::size_t>(bc)][static_cast<std::size_t>(bp)];
        if (cd.rigid) {
          Group& g = groups[static_cast<std::size_t>(bc)];
          g.attached = true;
          g.parent = bp;
          g.joint_rms = cd.cost;
          g.kind = "rigid";
          continue;
        }
        attach(bc, bp, cd.centre, cd.rms);
      }
  };
  // A posed group that no segment explains may hang from a swing joint (a thigh with one marker): the
  // swing joint's centre, seen in the group's frame, keeps its distance to the joint between them. The
  // swing segment is then posed from its marker and the two centres, and the group becomes its child.
  auto link_through_swing = [&]() {
    double best = kInf;
    int bg = -1, bs = -1;
    Vector3d bcentre = Vector3d::Zero();
    for (int gi = 0; gi < ng; ++gi) {
      const Group& g = groups[static_cast<std::size_t>(gi)];
      if (g.attached || !g.posed) continue;
      for (int si = 0; si < ng; ++si) {
        const Group& sg = groups[static_cast<std::size_t>(si)];
        if (sg.kind != "swing") continue;
        const Group& pg = groups[static_cast<std::size_t>(sg.parent)];
        LocalTracks lt;
        lt.per_marker.resize(1);
        lt.frames.resize(1);
        for (int f = 0; f < ns; ++f) {
          const Pose &pp = pg.poses[static_cast<std::size_t>(f)], &gp = g.poses[static_cast<std::size_t>(f)];
          if (pp.ok && gp.ok) lt.per_marker[0].push_back(gp.to_local(pp.to_lab(sg.centre_in_parent))), lt.frames[0].push_back(f);
        }
        if (static_cast<int>(lt.frames[0].size()) < options.min_pair_frames) continue;
        Vector3d gc = Vector3d::Zero();
        for (const auto& q : g.shape) gc += q;
        gc /= static_cast<double>(g.shape.size());
        const CentreFit fit = fit_centre(lt, gc, options.min_pair_frames);
        if (!(fit.rms <= options.max_joint_rms) || fit.rms >= best) continue;
        double dg = kInf;
        for (const auto& q : g.shape) dg = std::min(dg, (q - fit.centre).norm());
        if (dg > options.max_joint_reach) continue;
        best = fit.rms, bg = gi, bs = si, bcentre = fit.centre;
      }
    }
    if (bg < 0) return false;
    Group& sg = groups[static_cast<std::size_t>(bs)];
    Group& g = groups[static_cast<std::size_t>(bg)];
    sg.extra = {{sg.parent, sg.centre_in_parent}, {bg, bcentre}};
    if (!pose_group(sg)) {
      sg.extra.clear();
      return false;
    }
    sg.kind = "ball";
    joint_origin(sg);
    // The child's joint centre in the new segment's frame, averaged over the frames.
    Vector3d sum = Vector3d::Zero();
    int n = 0;
    for (int f = 0; f < ns; ++f) {
      const Pose &sp = sg.poses[static_cast<std::size_t>(f)], &gp = g.poses[static_cast<std::size_t>(f)];
      if (sp.ok && gp.ok) sum += sp.to_local(gp.to_lab(bcentre)), ++n;
    }
    if (n == 0) return false;
    add_parent(bs);
    attach(bg, bs, sum / n, best);
    return true;
  };
  // Grow; link through swing joints; a posed group still unexplained becomes a free body (a prop, or a
  // body part whose joint the take does not show) under the root, and growing goes on from it.
  for (;;) {
    grow();
    if (link_through_swing()) continue;
    int free_group = -1;
    for (int gi = 0; gi < ng; ++gi) {
      const Group& g = groups[static_cast<std::size_t>(gi)];
      if (!g.attached && g.posed &&
          (free_group < 0 || g.markers.size() > groups[static_cast<std::size_t>(free_group)].markers.size()))
        free_group = gi;
    }
    if (free_group < 0) break;
    Group& g = groups[static_cast<std::size_t>(free_group)];
    g.attached = true;
    g.parent = root;
    g.kind = "free";
    Vector3d c = Vector3d::Zero();
    for (const auto& q : g.shape) c += q;
    g.origin = c / static_cast<double>(g.shape.size());
    add_parent(free_group);
  }
  for (auto& g : groups) {
    if (g.attached) continue;
    for (int i : g.markers)
      report.left_out.push_back(fmt::format("{}: moves rigidly with no segment and about no joint centre of one "
                                            "(best fits above {:.0f} mm)",
                                            labels[static_cast<std::size_t>(i)], 1e3 * options.max_joint_rms));
  }

  // Re-rooting: the tree grew from the most central group in space; its root becomes the segment (3+
  // markers of its own) from which the markers are fewest joints away (the pelvis of a lower-body set,
  // not a shank near the markers' centroid). Joints are points of both segments, so flipping the edges
  // on the way swaps each joint's two descriptions.
  {
    auto path_to_root = [&](int g) {
      std::vector<int> path;
      for (int q = g; q >= 0; q = groups[static_cast<std::size_t>(q)].parent) path.push_back(q);
      return path;  // g ... root
    };
    int best = root;
    long best_sum = std::numeric_limits<long>::max();
    for (int c = 0; c < ng; ++c) {
      const Group& cg = groups[static_cast<std::size_t>(c)];
      if (!cg.attached || !cg.posed || cg.markers.size() < 3 || cg.kind == "free" || cg.kind == "rigid") continue;
      // Hops from c to every attached group: via their lowest common ancestor. A free body has no joint
      // to its parent, so no root is looked for beyond one.
      const std::vector<int> pc = path_to_root(c);
      bool through_free = false;
      for (std::size_t i = 1; i + 1 < pc.size(); ++i) through_free |= groups[static_cast<std::size_t>(pc[i])].kind == "free";
      if (through_free) continue;
      long sum = 0;
      for (int g = 0; g < ng; ++g) {
        const Group& gg = groups[static_cast<std::size_t>(g)];
        if (!gg.attached) continue;
        const std::vector<int> pg = path_to_root(g);
        int common = 0;
        while (common < static_cast<int>(std::min(pc.size(), pg.size())) &&
               pc[pc.size() - 1 - static_cast<std::size_t>(common)] == pg[pg.size() - 1 - static_cast<std::size_t>(common)])
          ++common;
        sum += static_cast<long>(gg.markers.size()) * ((static_cast<long>(pc.size()) - common) + (static_cast<long>(pg.size()) - common));
      }
      if (sum < best_sum) best_sum = sum, best = c;
    }
    if (best != root) {
      const std::vector<int> path = path_to_root(best);  // best = r_n ... r_0 = root
      // Old joint of r_i (to its parent r_{i-1}): centre in the parent's frame and origin in its own.
      struct Edge { int child, parent; Vector3d in_parent, in_child; double rms; };
      std::vector<Edge> edges;
      for (std::size_t i = 0; i + 1 < path.size(); ++i) {
        const Group& c = groups[static_cast<std::size_t>(path[i])];
        edges.push_back({path[i], path[i + 1], c.centre_in_parent, c.origin, c.joint_rms});
      }
      for (const Edge& e : edges) {
        Group& np = groups[static_cast<std::size_t>(e.parent)];  // becomes the child
        np.parent = e.child;
        np.centre_in_parent = e.in_child;
        np.origin = e.in_parent;
        np.joint_rms = e.rms;
        np.kind = "ball";
      }
      Group& nr = groups[static_cast<std::size_t>(best)];
      nr.parent = -1;
      nr.kind = "root";
      nr.joint_rms = 0.0;
      Vector3d c = Vector3d::Zero();
      for (std::size_t i = 0; i < nr.markers.size(); ++i) c += nr.shape[i];
      nr.origin = c / static_cast<double>(nr.markers.size());
      for (auto& g : groups)
        if (g.kind == "free") g.parent = best;
      root = best;
    }
  }

  // 4. The skeleton: joints in tree order (parents first).
  std::vector<int> order = {root};
  for (std::size_t q = 0; q < order.size(); ++q)
    for (int g = 0; g < ng; ++g) {
      const Group& gg = groups[static_cast<std::size_t>(g)];
      if (gg.attached && gg.parent == order[q] && gg.kind != "rigid") order.push_back(g);
    }
  // The lab's vertical: the axis along which the markers of a frame extend most (median over frames).
  int vertical = 2;
  {
    std::array<std::vector<double>, 3> ext;
    for (int s = 0; s < ns; ++s) {
      Vector3d lo = Vector3d::Constant(kInf), hi = -lo;
      int n = 0;
      for (int i = 0; i < k; ++i)
        if (smp.seen(s, i)) lo = lo.cwiseMin(smp.at(s, i)), hi = hi.cwiseMax(smp.at(s, i)), ++n;
      if (n >= 3)
        for (int a = 0; a < 3; ++a) ext[static_cast<std::size_t>(a)].push_back(hi(a) - lo(a));
    }
    double best = -1.0;
    for (int a = 0; a < 3; ++a) {
      const double e = quantile(ext[static_cast<std::size_t>(a)], 0.5);
      if (e > best) best = e, vertical = a;
    }
  }
  const Dof rot_dof[3] = {Dof::kRx, Dof::kRy, Dof::kRz};
  const Dof tr_dof[3] = {Dof::kTx, Dof::kTy, Dof::kTz};

  std::set<std::string> used_names;
  std::vector<int> joint_of(static_cast<std::size_t>(ng), -1);
  std::vector<Joint> joints;
  // Segment orientation relative to its joint frame: the joint frame is the segment's shape frame at
  // its origin (post_rotation undoes the principal axes), so children and markers use shape coordinates.
  for (int g : order) {
    Group& gg = groups[static_cast<std::size_t>(g)];
    Joint j;
    j.name = g == root ? "root" : joint_name_for(labels, gg, used_names);
    if (g == root) used_names.insert("root");
    j.parent = gg.parent < 0 ? -1 : joint_of[static_cast<std::size_t>(gg.parent)];
    joint_of[static_cast<std::size_t>(g)] = static_cast<int>(joints.size());
    AutoSegment seg;
    seg.joint = j.name;
    seg.kind = gg.kind;
    seg.joint_rms = gg.joint_rms;
    seg.pose_coverage = gg.coverage;
    for (int i : gg.markers) seg.markers.push_back(labels[static_cast<std::size_t>(i)]);
    if (gg.kind == "root" || gg.kind == "free") {
      const Group* parent = gg.parent >= 0 ? &groups[static_cast<std::size_t>(gg.parent)] : nullptr;
      if (parent) {
        // A free body: its origin relative to the root's at the mean, translations along the root's axes.
        j.offset = Vector3d::Zero();
        seg.parent = "root";
      }
      for (int a = 0; a < 3; ++a) j.channels.push_back(tr_dof[a]);
      // The vertical axis first: the heading of a body turns freely, its tilt stays small.
      j.channels.push_back(rot_dof[vertical]);
      j.channels.push_back(rot_dof[(vertical + 2) % 3]);
      j.channels.push_back(rot_dof[(vertical + 1) % 3]);
      joints.push_back(std::move(j));
      report.segments.push_back(std::move(seg));
      continue;
    }
    const Group& pg = groups[static_cast<std::size_t>(gg.parent)];
    seg.parent = joints[static_cast<std::size_t>(j.parent)].name;
    j.offset = gg.centre_in_parent - pg.origin;
    if (gg.kind == "swing") {
      // A lone marker (or a collinear pair) about the centre: x along its mean direction, two channels.
      Vector3d u = Vector3d::Zero();
      const LocalTracks lt = local_tracks(smp, gg, pg);
      std::vector<Vector3d> dirs;
      for (const auto& v : lt.per_marker)
        for (const auto& y : v)
          if ((y - gg.centre_in_parent).norm() > 1e-6) dirs.push_back((y - gg.centre_in_parent).normalized()), u += dirs.back();
      u = u.norm() > 1e-9 ? u.normalized() : Vector3d::UnitX();
      const Matrix3d pre = Eigen::Quaterniond::FromTwoVectors(Vector3d::UnitX(), u).toRotationMatrix();
      j.pre_rotation = pre;
      j.channels = {Dof::kRy, Dof::kRz};
      if (options.limit_margin >= 0 && !dirs.empty()) {
        std::vector<double> a, b;
        for (const auto& d : dirs) {
          const Vector3d v = pre.transpose() * d;
          b.push_back(std::asin(std::clamp(v.y(), -1.0, 1.0)));
          a.push_back(std::atan2(-v.z(), v.x()));
        }
        for (auto* vals : {&a, &b}) {
          ChannelLimit lim;
          lim.lo = std::max(-std::numbers::pi, quantile(*vals, 0.01) - options.limit_margin);
          lim.hi = std::min(std::numbers::pi, quantile(*vals, 0.99) + options.limit_margin);
          j.limits.push_back(lim);
        }
      }
      // Marker offsets: along x at their mean distance, in the frame after the channels.
      gg.shape.clear();
      for (const auto& v : lt.per_marker) {
        std::vector<double> d;
        for (const auto& y : v) d.push_back((y - gg.centre_in_parent).norm());
        gg.shape.push_back(Vector3d(quantile(d, 0.5), 0, 0));
      }
      gg.origin = Vector3d::Zero();
      joints.push_back(std::move(j));
      report.segments.push_back(std::move(seg));
      continue;
    }
    // A ball or hinge: relative rotations D = M^T R_P^T R_C about the mean M, principal axes of log D.
    std::vector<Matrix3d> rel;
    for (int s = 0; s < ns; ++s) {
      const Pose &pp = pg.poses[static_cast<std::size_t>(s)], &pc = gg.poses[static_cast<std::size_t>(s)];
      if (pp.ok && pc.ok) rel.push_back(pp.R.transpose() * pc.R);
    }
    Matrix3d sum = Matrix3d::Zero();
    for (const auto& r : rel) sum += r;
    Matrix3d mean = nearest_rotation(sum);
    Matrix3d cov = Matrix3d::Zero();
    for (const auto& r : rel) {
      const Vector3d w = log_rotation(mean.transpose() * r);
      cov += w * w.transpose();
    }
    cov /= std::max<std::size_t>(rel.size(), 1);
    Eigen::SelfAdjointEigenSolver<Matrix3d> es(cov);
    const Vector3d e1 = es.eigenvectors().col(2), e2 = es.eigenvectors().col(1);
    Matrix3d axes;
    axes.col(0) = e1;
    axes.col(1) = e2;
    axes.col(2) = e1.cross(e2);
    for (int a = 0; a < 3; ++a) seg.rotation_spread[static_cast<std::size_t>(a)] = std::sqrt(std::max(0.0, es.eigenvalues()(2 - a)));
    j.pre_rotation = mean * axes;
    j.post_rotation = axes.transpose();
    // x = largest turn first, z = smallest in the middle (far from gimbal lock), y last; an axis the
    // joint hardly turns about gets no channel (a knee becomes a hinge or a two-axis joint).
    j.channels.clear();
    const std::array<Dof, 3> by_spread = {Dof::kRx, Dof::kRy, Dof::kRz};
    for (Dof d : {Dof::kRx, Dof::kRz, Dof::kRy}) {
      const int a = d == Dof::kRx ? 0 : d == Dof::kRy ? 1 : 2;
      if (a == 0 || seg.rotation_spread[static_cast<std::size_t>(a)] >= options.min_axis_spread) j.channels.push_back(by_spread[static_cast<std::size_t>(a)]);
    }
    if (j.channels.size() == 1) gg.kind = seg.kind = "hinge";
    if (j.channels.size() == 2) gg.kind = seg.kind = "2-axis";
    if (options.limit_margin >= 0 && !rel.empty()) {
      const EulerOrder eo = {Axis::kX, Axis::kZ, Axis::kY};
      std::array<std::vector<double>, 3> vals;  // by axis x, y, z
      for (const auto& r : rel) {
        const Vector3d ang = matrix_to_euler(axes.transpose() * mean.transpose() * r * axes, eo);
        vals[0].push_back(ang(0));
        vals[2].push_back(ang(1));
        vals[1].push_back(ang(2));
      }
      for (Dof d : j.channels) {
        auto& v = vals[static_cast<std::size_t>(dof_axis(d))];
        ChannelLimit lim;
        lim.lo = std::max(-std::numbers::pi, quantile(v, 0.01) - options.limit_margin);
        lim.hi = std::min(std::numbers::pi, quantile(v, 0.99) + options.limit_margin);
        j.limits.push_back(lim);
      }
    }
    joints.push_back(std::move(j));
    report.segments.push_back(std::move(seg));
  }

  // Markers: each on its group's joint, in the take's column order; rigid riders on their segment.
  Subject& subject = result.subject;
  subject.name = options.name;
  subject.skeleton = Skeleton(std::move(joints), 1.0);
  std::vector<std::uint8_t> placed(static_cast<std::size_t>(k), 0);
  std::vector<LayoutMarker> markers(static_cast<std::size_t>(k));
  for (int g = 0; g < ng; ++g) {
    const Group& gg = groups[static_cast<std::size_t>(g)];
    if (!gg.attached) continue;
    if (gg.kind == "rigid") {
      const Group& pg = groups[static_cast<std::size_t>(gg.parent)];
      const LocalTracks lt = local_tracks(smp, gg, pg);
      for (std::size_t i = 0; i < gg.markers.size(); ++i) {
        Vector3d m = Vector3d::Zero();
        for (const auto& y : lt.per_marker[i]) m += y;
        m /= static_cast<double>(std::max<std::size_t>(lt.per_marker[i].size(), 1));
        const int mi = gg.markers[i];
        markers[static_cast<std::size_t>(mi)].attachments = {{joint_of[static_cast<std::size_t>(gg.parent)], 1.0, m - pg.origin}};
        placed[static_cast<std::size_t>(mi)] = 1;
        report.rigid.push_back(fmt::format("{} on {} ({:.1f} mm)", labels[static_cast<std::size_t>(mi)],
                                           subject.skeleton.joint(joint_of[static_cast<std::size_t>(gg.parent)]).name,
                                           1e3 * gg.joint_rms));
      }
      continue;
    }
    for (std::size_t i = 0; i < gg.markers.size(); ++i) {
      const int mi = gg.markers[i];
      markers[static_cast<std::size_t>(mi)].attachments = {{joint_of[static_cast<std::size_t>(g)], 1.0, gg.shape[i] - gg.origin}};
      placed[static_cast<std::size_t>(mi)] = 1;
    }
  }
  for (int i = 0; i < k; ++i) {
    if (!placed[static_cast<std::size_t>(i)]) continue;
    markers[static_cast<std::size_t>(i)].label = std::string(strip_subject_prefix(labels[static_cast<std::size_t>(i)]));
    subject.layout.markers.push_back(std::move(markers[static_cast<std::size_t>(i)]));
  }
  subject.lab = LabTransform{};
  subject.validate();

  // The rigid model's RMS over the posed segments' fits.
  {
    double ss = 0.0;
    std::size_t n = 0;
    for (const auto& g : groups) {
      if (!g.posed || g.kind == "swing") continue;
      for (int s = 0; s < ns; ++s) {
        const Pose& p = g.poses[static_cast<std::size_t>(s)];
        if (!p.ok) continue;
        for (std::size_t i = 0; i < g.markers.size(); ++i)
          if (smp.seen(s, g.markers[i])) ss += (p.to_lab(g.shape[i]) - smp.at(s, g.markers[i])).squaredNorm(), ++n;
      }
    }
    report.marker_rms = n ? std::sqrt(ss / static_cast<double>(n)) : 0.0;
  }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return result;
}

}  // namespace kinrepair
