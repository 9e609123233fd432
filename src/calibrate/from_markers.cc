// Calibration from markers alone, starting from a template (see calibrate/from_markers.h).
#include "kinrepair/calibrate/from_markers.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include <Eigen/Dense>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "kinrepair/skeleton/forward_kinematics.h"
#include "kinrepair/subject/skinning.h"

namespace kinrepair {
namespace {

using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;

// Forward-difference step of the numeric bone-scale derivatives (dimensionless scale).
constexpr double kScaleStep = 1e-6;

// "lfemur" <-> "rfemur", "LeftArm" <-> "RightArm"; empty when the name has no side prefix.
std::string mirror_name(const std::string& n) {
  for (auto [a, b] : {std::pair{"Left", "Right"}, {"Right", "Left"}, {"left", "right"}, {"right", "left"}})
    if (n.rfind(a, 0) == 0) return b + n.substr(std::string(a).size());
  if (n.size() > 1) {
    for (auto [a, b] : {std::pair{'l', 'r'}, {'r', 'l'}, {'L', 'R'}, {'R', 'L'}})
      if (n[0] == a) return b + n.substr(1);
  }
  return {};
}

// The problem's fixed data: template, sample frames, observations per layout marker.
struct Problem {
  const Subject* tmpl = nullptr;
  const MarkerCalibrateOptions* options = nullptr;
  int num_frames = 0, num_markers = 0, num_channels = 0;
  std::vector<int> group;  // per joint: its scale group, -1 when the joint has no bone to scale
  int num_groups = 0;
  std::vector<int> group_size;
  std::vector<std::vector<Vector3d>> observed;      // [frame][layout marker], lab metres
  std::vector<std::vector<std::uint8_t>> valid;     // [frame][layout marker]
  std::vector<std::vector<Vector3d>> template_offsets;  // [marker][attachment], skeleton units
};

// Parameters: a scale per group, per attachment its offset divided by its joint's scale, the poses.
struct State {
  std::vector<double> scale;
  std::vector<std::vector<Vector3d>> unit_offset;
  std::vector<double> poses;  // frame-major, num_channels each
  double cost = 0.0;
};

double joint_scale(const Problem& p, const std::vector<double>& scale, int j) {
  const int g = p.group[static_cast<std::size_t>(j)];
  return g < 0 ? 1.0 : scale[static_cast<std::size_t>(g)];
}

// Writes the state's skeleton and offsets into `subject` (topology unchanged, so that a
// SolveWorkspace built for it stays valid).
void apply(const Problem& p, const std::vector<double>& scale, const std::vector<std::vector<Vector3d>>& unit,
           Subject& subject) {
  std::vector<Joint> joints = p.tmpl->skeleton.joints();
  for (int j = 0; j < static_cast<int>(joints.size()); ++j) {
    Joint& jt = joints[static_cast<std::size_t>(j)];
    if (jt.parent >= 0) jt.offset *= joint_scale(p, scale, jt.parent);
    if (jt.end_site) *jt.end_site *= joint_scale(p, scale, j);
  }
  subject.skeleton = Skeleton(std::move(joints), p.tmpl->skeleton.metres_per_unit());
  for (int m = 0; m < p.num_markers; ++m) {
    auto& atts = subject.layout.markers[static_cast<std::size_t>(m)].attachments;
    for (std::size_t a = 0; a < atts.size(); ++a)
      atts[a].offset = joint_scale(p, scale, atts[a].joint) * unit[static_cast<std::size_t>(m)][a];
  }
}

double prior_cost(const Problem& p, const State& s) {
  const MarkerCalibrateOptions& o = *p.options;
  const double lab = p.tmpl->lab.scale;
  double e = 0.0;
  for (int m = 0; m < p.num_markers; ++m) {
    const auto& atts = p.tmpl->layout.markers[static_cast<std::size_t>(m)].attachments;
    for (std::size_t a = 0; a < atts.size(); ++a) {
      const double k = joint_scale(p, s.scale, atts[a].joint);
      const Vector3d d = lab * k * (s.unit_offset[m][a] - p.template_offsets[m][a]);
      e += o.offset_regularisation * d.squaredNorm();
    }
  }
  for (int g = 0; g < p.num_groups; ++g)
    e += o.scale_regularisation * p.group_size[g] * std::pow(s.scale[g] - 1, 2);
  return e;
}

// Data term of E at the state's poses for the subject the workspace was built for; per-marker sums
// of squared errors and counts are accumulated when given.
double data_cost(const Problem& p, const State& s, SolveWorkspace& ws, std::vector<double>* sq = nullptr,
                 std::vector<int>* count = nullptr) {
  double e = 0.0;
  for (int f = 0; f < p.num_frames; ++f) {
    ws.evaluate({s.poses.data() + static_cast<std::size_t>(f) * p.num_channels,
                 static_cast<std::size_t>(p.num_channels)});
    const Vector3d* x = ws.markers_lab();
    for (int m = 0; m < p.num_markers; ++m) {
      if (!p.valid[f][m]) continue;
      const double d = (x[m] - p.observed[f][m]).squaredNorm();
      e += d;
      if (sq) (*sq)[m] += d, (*count)[m] += 1;
    }
  }
  return e;
}

void solve_poses(const Problem& p, const Subject& subject, State& s, SolveWorkspace& ws) {
  for (int f = 0; f < p.num_frames; ++f) {
    std::span<double> q(s.poses.data() + static_cast<std::size_t>(f) * p.num_channels,
                        static_cast<std::size_t>(p.num_channels));
    solve_frame(subject, p.observed[f], p.valid[f], q, q, p.options->solve, ws);
  }
}

// Step 1: every marker's offsets by linear least squares with the poses and scales fixed (the
// skinned marker is affine in its offsets: x = c + sum_a J_a z_a).
void fit_offsets(const Problem& p, State& s, const Subject& subject, SolveWorkspace& ws) {
  std::vector<MatrixXd> normal(static_cast<std::size_t>(p.num_markers));
  std::vector<VectorXd> rhs(static_cast<std::size_t>(p.num_markers));
  for (int m = 0; m < p.num_markers; ++m) {
    const int na = static_cast<int>(subject.layout.markers[m].attachments.size());
    normal[m] = MatrixXd::Zero(3 * na, 3 * na);
    rhs[m] = VectorXd::Zero(3 * na);
  }
  MatrixXd jm;
  for (int f = 0; f < p.num_frames; ++f) {
    ws.evaluate({s.poses.data() + static_cast<std::size_t>(f) * p.num_channels,
                 static_cast<std::size_t>(p.num_channels)});
    const RigidTransform* g = ws.globals();
    const Vector3d* x = ws.markers_lab();
    for (int m = 0; m < p.num_markers; ++m) {
      if (!p.valid[f][m]) continue;
      const auto& atts = subject.layout.markers[m].attachments;
      const int na = static_cast<int>(atts.size());
      jm.resize(3, 3 * na);
      Vector3d c = x[m];
      for (int a = 0; a < na; ++a) {
        jm.middleCols(3 * a, 3) = attachment_offset_jacobian(subject, g, m, a);
        c -= jm.middleCols(3 * a, 3) * atts[a].offset;
      }
      normal[m] += jm.transpose() * jm;
      rhs[m] += jm.transpose() * (p.observed[f][m] - c);
    }
  }
  const double w = p.options->offset_regularisation * std::pow(p.tmpl->lab.scale, 2);
  for (int m = 0; m < p.num_markers; ++m) {
    const auto& atts = subject.layout.markers[m].attachments;
    for (std::size_t a = 0; a < atts.size(); ++a) {
      const double k = joint_scale(p, s.scale, atts[a].joint);
      normal[m].block<3, 3>(3 * a, 3 * a) += w * Eigen::Matrix3d::Identity();
      rhs[m].segment<3>(3 * a) += w * k * p.template_offsets[m][a];
    }
    const VectorXd z = normal[m].ldlt().solve(rhs[m]);
    for (std::size_t a = 0; a < atts.size(); ++a)
      s.unit_offset[m][a] = z.segment<3>(3 * a) / joint_scale(p, s.scale, atts[a].joint);
  }
}

// Step 2's normal equations: Gauss-Newton in the scales with every frame's pose eliminated to first
// order, so that a scale change is judged with the poses following it (the pose Jacobian is analytic,
// the scale columns are forward differences through FK and skinning).
void scale_normal_equations(const Problem& p, const State& s, const Subject& subject, SolveWorkspace& ws,
                            MatrixXd& h, VectorXd& grad) {
  const int ng = p.num_groups, nc = p.num_channels, nm = p.num_markers;
  std::vector<Subject> moved(static_cast<std::size_t>(ng), subject);
  for (int g = 0; g < ng; ++g) {
    std::vector<double> sc = s.scale;
    sc[g] += kScaleStep;
    apply(p, sc, s.unit_offset, moved[g]);
  }
  h = MatrixXd::Zero(ng, ng);
  grad = VectorXd::Zero(ng);
  MatrixXd jq, jk(3 * nm, ng);
  VectorXd r(3 * nm);
  std::vector<RigidTransform> globals(static_cast<std::size_t>(subject.skeleton.num_joints()));
  std::vector<Vector3d> xp(static_cast<std::size_t>(nm));
  for (int f = 0; f < p.num_frames; ++f) {
    const double* q = s.poses.data() + static_cast<std::size_t>(f) * nc;
    ws.marker_jacobian({q, static_cast<std::size_t>(nc)}, jq);
    const Vector3d* x = ws.markers_lab();
    for (int m = 0; m < nm; ++m) {
      if (p.valid[f][m]) {
        r.segment<3>(3 * m) = p.observed[f][m] - x[m];
      } else {
        r.segment<3>(3 * m).setZero();
        jq.middleRows(3 * m, 3).setZero();
      }
    }
    for (int g = 0; g < ng; ++g) {
      forward_kinematics(moved[g].skeleton, q, globals.data());
      skin_markers(moved[g], globals.data(), xp.data());
      for (int m = 0; m < nm; ++m)
        jk.block<3, 1>(3 * m, g) = p.valid[f][m] ? Vector3d((xp[m] - x[m]) / kScaleStep) : Vector3d::Zero();
    }
    MatrixXd a = jq.transpose() * jq;
    // Channels no marker moves (fingers) would make A singular; a tiny ridge keeps them put.
    a.diagonal().array() += 1e-9 + 1e-8 * a.diagonal().maxCoeff();
    const Eigen::LDLT<MatrixXd> ldlt(a);
    const MatrixXd b = jq.transpose() * jk;
    const VectorXd jr = jq.transpose() * r;
    h += jk.transpose() * jk - b.transpose() * ldlt.solve(b);
    grad += jk.transpose() * r - b.transpose() * ldlt.solve(jr);
  }
  for (int g = 0; g < ng; ++g) {
    const double w = p.options->scale_regularisation * p.group_size[g];
    h(g, g) += w;
    grad[g] -= w * (s.scale[g] - 1.0);
  }
}

double total_cost(const Problem& p, const State& s, SolveWorkspace& ws) {
  return data_cost(p, s, ws) + prior_cost(p, s);
}

}  // namespace

void MarkerCalibrateOptions::validate() const {
  auto bad = [](const std::string& what) { throw Error("calibrate from markers: " + what); };
  if (sample_frames < 1) bad(fmt::format("sample_frames must be >= 1, got {}", sample_frames));
  if (min_frames < 1) bad(fmt::format("min_frames must be >= 1, got {}", min_frames));
  if (!(min_valid_fraction >= 0 && min_valid_fraction <= 1))
    bad(fmt::format("min_valid_fraction must be in [0, 1], got {}", min_valid_fraction));
  if (!(min_matched_fraction >= 0 && min_matched_fraction <= 1))
    bad(fmt::format("min_matched_fraction must be in [0, 1], got {}", min_matched_fraction));
  if (!(scale_regularisation >= 0 && std::isfinite(scale_regularisation)))
    bad(fmt::format("scale_regularisation must be finite and >= 0, got {}", scale_regularisation));
  if (!(offset_regularisation >= 0 && std::isfinite(offset_regularisation)))
    bad(fmt::format("offset_regularisation must be finite and >= 0, got {}", offset_regularisation));
  if (!(min_scale > 0 && min_scale <= 1 && max_scale >= 1 && std::isfinite(max_scale)))
    bad(fmt::format("need 0 < min_scale <= 1 <= max_scale, got {} and {}", min_scale, max_scale));
  if (max_rounds < 0) bad(fmt::format("max_rounds must be >= 0, got {}", max_rounds));
  if (!(tolerance >= 0)) bad(fmt::format("tolerance must be >= 0, got {}", tolerance));
  solve.validate();
}

std::string TemplateCalibrationReport::to_text() const {
  std::string out = fmt::format("{} sample frames, {} rounds{}: marker RMS {:.2f} mm (template {:.2f} mm)\n",
                                frames.size(), rounds, converged ? " (converged)" : "", rms * 1e3,
                                template_rms * 1e3);
  for (std::size_t m = 0; m < labels.size(); ++m)
    out += fmt::format("  {:<8} {:6.2f} mm  {:3d} frames\n", labels[m], marker_rms[m] * 1e3,
                       marker_samples[m]);
  if (!missing.empty()) out += fmt::format("  not in the take: {}\n", fmt::join(missing, ", "));
  out += "bone scales:";
  for (std::size_t j = 0; j < joints.size(); ++j)
    if (bone_scale[j] != 1.0) out += fmt::format(" {} {:.3f}", joints[j], bone_scale[j]);
  out += "\n";
  return out;
}

TemplateCalibration calibrate_from_markers(const MarkerTake& take, const Subject& template_subject,
                                         const MarkerCalibrateOptions& options) {
  options.validate();
  template_subject.validate();
  const Subject& tmpl = template_subject;
  const int nm = tmpl.layout.num_markers();
  const int nc = tmpl.skeleton.num_channels();
  const int nj = tmpl.skeleton.num_joints();

  // Labels: missing template markers are allowed up to min_matched_fraction.
  MatchOptions mo;
  mo.allow_missing = true;
  const MarkerMatch match = match_markers(tmpl.layout, take, mo);
  const int matched = nm - static_cast<int>(match.missing.size());
  TemplateCalibrationReport report;
  for (int i : match.missing) report.missing.push_back(tmpl.layout.markers[i].label);
  if (matched < 3 || matched < options.min_matched_fraction * nm)
    throw Error(fmt::format("calibrate from markers: only {} of the template's {} markers are in the take "
                            "(need {:.0f}%); missing: {}",
                            matched, nm, 100 * options.min_matched_fraction,
                            fmt::join(report.missing, ", ")));

  // Sample frames: per span of the take its best-covered frame, among the well-covered ones.
  std::vector<int> count(static_cast<std::size_t>(take.num_frames()), 0);
  for (int f = 0; f < take.num_frames(); ++f)
    for (int m = 0; m < nm; ++m)
      if (match.take_column[m] >= 0 && take.valid(f, match.take_column[m])) ++count[f];
  const int need = std::max(3, static_cast<int>(std::ceil(options.min_valid_fraction * matched)));
  std::vector<int> frames;
  const int n = take.num_frames(), spans = std::min(options.sample_frames, std::max(n, 1));
  for (int i = 0; i < spans; ++i) {
    const int lo = static_cast<int>(static_cast<long long>(n) * i / spans);
    const int hi = static_cast<int>(static_cast<long long>(n) * (i + 1) / spans);
    int best = -1;
    for (int f = lo; f < hi; ++f)
      if (count[f] >= need && (best < 0 || count[f] > count[best])) best = f;
    if (best >= 0) frames.push_back(best);
  }
  if (static_cast<int>(frames.size()) < options.min_frames)
    throw Error(fmt::format("calibrate from markers: only {} sample frames with >= {} of the {} matched "
                            "markers valid (need {})",
                            frames.size(), need, matched, options.min_frames));

  Problem p;
  p.tmpl = &tmpl;
  p.options = &options;
  p.num_frames = static_cast<int>(frames.size());
  p.num_markers = nm;
  p.num_channels = nc;
  p.observed.assign(frames.size(), std::vector<Vector3d>(static_cast<std::size_t>(nm), Vector3d::Zero()));
  p.valid.assign(frames.size(), std::vector<std::uint8_t>(static_cast<std::size_t>(nm), 0));
  for (int i = 0; i < p.num_frames; ++i)
    for (int m = 0; m < nm; ++m) {
      const int c = match.take_column[m];
      if (c >= 0 && take.valid(frames[i], c)) {
        p.observed[i][m] = take.position(frames[i], c);
        p.valid[i][m] = 1;
      }
    }
  // Scale groups: joints with a bone (a child away from their origin, or an end site).
  const Skeleton& sk = tmpl.skeleton;
  std::vector<std::uint8_t> has_bone(static_cast<std::size_t>(nj), 0);
  for (int j = 0; j < nj; ++j) {
    if (sk.joint(j).end_site && sk.joint(j).end_site->norm() > 1e-12) has_bone[j] = 1;
    for (int c : sk.children(j))
      if (sk.joint(c).offset.norm() > 1e-12) has_bone[j] = 1;
  }
  p.group.assign(static_cast<std::size_t>(nj), -1);
  for (int j = 0; j < nj; ++j) {
    if (!has_bone[j] || p.group[j] >= 0) continue;
    p.group[j] = p.num_groups;
    p.group_size.push_back(1);
    const int mirror = options.symmetric ? sk.find_joint(mirror_name(sk.joint(j).name)) : -1;
    if (mirror >= 0 && mirror != j && has_bone[mirror] && p.group[mirror] < 0) {
      p.group[mirror] = p.num_groups;
      ++p.group_size.back();
    }
    ++p.num_groups;
  }

  State s;
  s.scale.assign(static_cast<std::size_t>(p.num_groups), 1.0);
  for (const LayoutMarker& lm : tmpl.layout.markers) {
    std::vector<Vector3d> z;
    for (const MarkerAttachment& a : lm.attachments) z.push_back(a.offset);
    p.template_offsets.push_back(z);
    s.unit_offset.push_back(z);
  }
  Subject work = tmpl;
  if (!options.name.empty()) work.name = options.name;
  // One analysis of the subject for every solve below (calibration changes only offsets, not topology).
  const SolveModel model(work, options.solve);
  SolveWorkspace ws(model);

  // Round 0: the solver's robust cold start on every sample frame (chunks of one frame).
  {
    MarkerTake sub(p.num_frames, take.num_markers());
    sub.labels = take.labels;
    for (int i = 0; i < p.num_frames; ++i)
      for (int c = 0; c < take.num_markers(); ++c)
        if (take.valid(frames[i], c)) sub.set(i, c, take.position(frames[i], c));
    SolveOptions so = options.solve;
    so.chunk_frames = 1;
    so.warmup_frames = 0;
    so.allow_missing_markers = true;
    s.poses = solve_take(model, sub, so).motion.values;
  }
  s.cost = total_cost(p, s, ws);
  report.cost.push_back(s.cost);
  {
    int samples = 0;
    for (int f = 0; f < p.num_frames; ++f)
      for (int m = 0; m < nm; ++m) samples += p.valid[f][m];
    report.template_rms = std::sqrt(data_cost(p, s, ws) / std::max(samples, 1));
  }

  double lambda = 1e-3;
  for (int round = 1; round <= options.max_rounds; ++round) {
    const double before = s.cost;
    fit_offsets(p, s, work, ws);
    apply(p, s.scale, s.unit_offset, work);
    solve_poses(p, work, s, ws);
    s.cost = total_cost(p, s, ws);

    MatrixXd h;
    VectorXd grad;
    scale_normal_equations(p, s, work, ws, h, grad);
    for (int attempt = 0; attempt < 6 && p.num_groups > 0; ++attempt) {
      MatrixXd hd = h;
      hd.diagonal() += lambda * h.diagonal();
      const VectorXd step = hd.ldlt().solve(grad);
      State trial = s;
      for (int g = 0; g < p.num_groups; ++g)
        trial.scale[g] = std::clamp(s.scale[g] + step[g], options.min_scale, options.max_scale);
      apply(p, trial.scale, trial.unit_offset, work);
      solve_poses(p, work, trial, ws);
      trial.cost = total_cost(p, trial, ws);
      if (trial.cost < s.cost) {
        s = std::move(trial);
        lambda = std::max(lambda / 3, 1e-6);
        break;
      }
      lambda *= 10;
      apply(p, s.scale, s.unit_offset, work);
    }
    report.cost.push_back(s.cost);
    report.rounds = round;
    if (s.cost > before * (1 - options.tolerance)) {
      report.converged = true;
      break;
    }
  }
  apply(p, s.scale, s.unit_offset, work);

  report.labels.reserve(static_cast<std::size_t>(nm));
  for (const LayoutMarker& lm : tmpl.layout.markers) report.labels.push_back(lm.label);
  std::vector<double> sq(static_cast<std::size_t>(nm), 0.0);
  report.marker_samples.assign(static_cast<std::size_t>(nm), 0);
  const double e = data_cost(p, s, ws, &sq, &report.marker_samples);
  int samples = 0;
  for (int m = 0; m < nm; ++m) {
    samples += report.marker_samples[m];
    report.marker_rms.push_back(report.marker_samples[m] ? std::sqrt(sq[m] / report.marker_samples[m]) : 0.0);
  }
  report.rms = std::sqrt(e / std::max(samples, 1));
  report.frames = frames;
  for (int j = 0; j < nj; ++j) {
    report.joints.push_back(sk.joint(j).name);
    report.bone_scale.push_back(joint_scale(p, s.scale, j));
  }
  report.matched = matched;
  return {std::move(work), std::move(report)};
}

}  // namespace kinrepair
