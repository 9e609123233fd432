#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/LU>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <fmt/format.h>

#include "kinrepair/core/error.h"
#include "kinrepair/skeleton/euler.h"
#include "solve/workspace_impl.h"

namespace kinrepair {
namespace {

// IRLS weight of a residual of length r (metres) and the loss itself.
inline double robust_weight(RobustLoss loss, double k, double r) {
  switch (loss) {
    case RobustLoss::kHuber: return r <= k ? 1.0 : k / r;
    case RobustLoss::kCauchy: return 1.0 / (1.0 + (r * r) / (k * k));
    default: return 1.0;
  }
}
inline double robust_loss(RobustLoss loss, double k, double r) {
  switch (loss) {
    case RobustLoss::kHuber: return r <= k ? r * r : 2.0 * k * r - k * k;
    case RobustLoss::kCauchy: return k * k * std::log1p((r * r) / (k * k));
    default: return r * r;
  }
}

}  // namespace

SolveModel::Impl::Impl(const Subject& s, const std::vector<int>& frozen_channels) : subject(&s) {
  s.validate();
  const Skeleton& sk = s.skeleton;
  nj = sk.num_joints();
  nc = sk.num_channels();
  nm = s.layout.num_markers();
  frozen = frozen_channels;
  // Variables: the channels that are not frozen, in channel order.
  var_of_channel.assign(static_cast<std::size_t>(nc), 0);
  for (int c : frozen) {
    if (c < 0 || c >= nc) throw Error(fmt::format("solver: frozen channel {} is not in 0..{}", c, nc - 1));
    var_of_channel[static_cast<std::size_t>(c)] = -1;
  }
  for (int c = 0; c < nc; ++c) {
    lo.push_back(sk.channel_limit(c).lo);
    hi.push_back(sk.channel_limit(c).hi);
    is_translation.push_back(kinrepair::is_translation(sk.channel_dof(c)) ? 1 : 0);
    if (var_of_channel[static_cast<std::size_t>(c)] < 0) continue;
    var_of_channel[static_cast<std::size_t>(c)] = nv++;
    channel_of_var.push_back(c);
  }
  // ancestor[j][a]: joint a is on the root path of joint j (a == j included).
  std::vector<std::vector<char>> on_path(static_cast<std::size_t>(nj), std::vector<char>(static_cast<std::size_t>(nj), 0));
  for (int j = 0; j < nj; ++j)
    for (int a = j; a >= 0; a = sk.joint(a).parent) on_path[static_cast<std::size_t>(j)][static_cast<std::size_t>(a)] = 1;
  // Flattened attachments and per-marker groups (root-path joints of the attachments).
  att_start.push_back(0);
  group_start.push_back(0);
  gatt_start.push_back(0);
  gch_start.push_back(0);
  std::vector<std::vector<char>> couples(static_cast<std::size_t>(nj), std::vector<char>(static_cast<std::size_t>(nj), 0));
  for (int m = 0; m < nm; ++m) {
    const auto& atts = s.layout.markers[static_cast<std::size_t>(m)].attachments;
    const int first_att = att_start.back();
    for (std::size_t i = 0; i < atts.size(); ++i) {
      att_joint.push_back(atts[i].joint);
      att_marker_index.push_back(static_cast<int>(i));
    }
    att_start.push_back(static_cast<int>(att_joint.size()));
    std::vector<int> joints;
    for (int a = 0; a < nj; ++a) {
      bool any = false;
      for (const auto& att : atts) any = any || on_path[static_cast<std::size_t>(att.joint)][static_cast<std::size_t>(a)];
      if (any) joints.push_back(a);
    }
    for (int a : joints) {
      group_joint.push_back(a);
      for (std::size_t i = 0; i < atts.size(); ++i)
        if (on_path[static_cast<std::size_t>(atts[i].joint)][static_cast<std::size_t>(a)]) gatt.push_back(first_att + static_cast<int>(i));
      gatt_start.push_back(static_cast<int>(gatt.size()));
      const Joint& joint = sk.joint(a);
      for (int c = 0; c < joint.num_channels(); ++c) chain_channel.push_back(joint.first_channel + c);
      gch_start.push_back(static_cast<int>(chain_channel.size()));
      for (int b : joints) couples[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)] = 1;
    }
    group_start.push_back(static_cast<int>(group_joint.size()));
    int depth = 0;
    for (int j = atts[0].joint; j > 0; j = sk.joint(j).parent) depth += sk.joint(j).num_channels() > 0 ? 1 : 0;
    marker_depth.push_back(depth);
  }
  // Chain groups: markers whose chains hold the same variables (e.g. all rigid markers of one joint).
  {
    std::vector<std::vector<int>> lists;
    std::vector<std::vector<int>> members;
    for (int m = 0; m < nm; ++m) {
      std::vector<int> vars;
      for (int gi = group_start[static_cast<std::size_t>(m)]; gi < group_start[static_cast<std::size_t>(m) + 1]; ++gi)
        for (int q = gch_start[static_cast<std::size_t>(gi)]; q < gch_start[static_cast<std::size_t>(gi) + 1]; ++q) {
          const int v = var_of_channel[static_cast<std::size_t>(chain_channel[static_cast<std::size_t>(q)])];
          if (v >= 0) vars.push_back(v);
        }
      std::size_t found = lists.size();
      for (std::size_t l = 0; l < lists.size(); ++l)
        if (lists[l] == vars) found = l;
      if (found == lists.size()) {
        lists.push_back(vars);
        members.emplace_back();
      }
      members[found].push_back(m);
    }
    cgroup_start.push_back(0);
    cgroup_var_start.push_back(0);
    for (std::size_t l = 0; l < lists.size(); ++l) {
      cgroup_markers.insert(cgroup_markers.end(), members[l].begin(), members[l].end());
      cgroup_start.push_back(static_cast<int>(cgroup_markers.size()));
      cgroup_vars.insert(cgroup_vars.end(), lists[l].begin(), lists[l].end());
      cgroup_var_start.push_back(static_cast<int>(cgroup_vars.size()));
    }
  }
  // The tree pattern holds when every coupled pair of joints lies on one root path.
  for (int a = 0; a < nj; ++a)
    for (int b = 0; b < nj; ++b)
      if (couples[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)] &&
          !on_path[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)] &&
          !on_path[static_cast<std::size_t>(b)][static_cast<std::size_t>(a)])
        tree_pattern = false;
  // Per variable, the earlier variables it can couple with.
  anc_start.push_back(0);
  for (int v = 0; v < nv; ++v) {
    const int jv = sk.channel_joint(channel_of_var[static_cast<std::size_t>(v)]);
    for (int u = 0; u < v; ++u) {
      const int ju = sk.channel_joint(channel_of_var[static_cast<std::size_t>(u)]);
      if (!tree_pattern || on_path[static_cast<std::size_t>(jv)][static_cast<std::size_t>(ju)]) anc.push_back(u);
    }
    anc_start.push_back(static_cast<int>(anc.size()));
  }
  // The cold start's root: three unfrozen Euler rotations and three unfrozen translations (x, y, z).
  {
    const Joint& root = sk.joint(0);
    int nrot = 0, ntr = 0;
    bool ok = true;
    for (int c = 0; c < root.num_channels(); ++c) {
      const Dof dof = root.channels[static_cast<std::size_t>(c)];
      const int ch = root.first_channel + c;
      ok = ok && var_of_channel[static_cast<std::size_t>(ch)] >= 0;
      if (kinrepair::is_rotation(dof)) {
        if (nrot < 3) {
          root_order[static_cast<std::size_t>(nrot)] = static_cast<Axis>(dof_axis(dof));
          root_rot[nrot] = ch;
        }
        ++nrot;
      } else {
        if (ntr < 3) root_tr[ntr] = ch;
        ++ntr;
      }
    }
    root_ok = ok && nrot == 3 && ntr == 3 && is_valid_euler_order(root_order);
    if (root_ok) {
      bool axes[3] = {false, false, false};
      for (int i = 0; i < 3; ++i) axes[dof_axis(sk.channel_dof(root_tr[i]))] = true;
      root_ok = axes[0] && axes[1] && axes[2];
    }
  }
}

const std::vector<ColdStartStage>& SolveModel::Impl::cold_start_stages() const {
  std::call_once(stages_once_, [this] {
    if (!root_ok) return;
    // Stage d frees the channels of the joints at most d channelled joints below the root and fits the
    // markers attached only to such joints (the rest held / ignored); the last stage, the ordinary
    // whole-body solve, is not one of them.
    const Skeleton& sk = subject->skeleton;
    std::vector<int> depth(static_cast<std::size_t>(nj), 0);
    for (int j = 1; j < nj; ++j)
      depth[static_cast<std::size_t>(j)] =
          depth[static_cast<std::size_t>(sk.joint(j).parent)] + (sk.joint(j).num_channels() > 0 ? 1 : 0);
    std::vector<int> mdepth(static_cast<std::size_t>(nm), 0);
    int max_depth = 0;
    for (int m = 0; m < nm; ++m) {
      for (const auto& att : subject->layout.markers[static_cast<std::size_t>(m)].attachments)
        mdepth[static_cast<std::size_t>(m)] =
            std::max(mdepth[static_cast<std::size_t>(m)], depth[static_cast<std::size_t>(att.joint)]);
      max_depth = std::max(max_depth, mdepth[static_cast<std::size_t>(m)]);
    }
    for (int d = 0; d < max_depth; ++d) {
      SolveOptions so;
      for (int c = 0; c < nc; ++c)
        if (depth[static_cast<std::size_t>(sk.channel_joint(c))] > d || var_of_channel[static_cast<std::size_t>(c)] < 0)
          so.frozen_channels.push_back(c);
      std::vector<std::uint8_t> markers(static_cast<std::size_t>(nm), 0);
      int count = 0;
      for (int m = 0; m < nm; ++m) {
        markers[static_cast<std::size_t>(m)] = mdepth[static_cast<std::size_t>(m)] <= d ? 1 : 0;
        count += markers[static_cast<std::size_t>(m)];
      }
      // Fewer than 3 markers even at full weight: never run (solve_take skips it as well).
      if (count < 3) continue;
      SolveModel model(*subject, so);
      stages_.push_back({std::move(so.frozen_channels), std::move(markers), std::move(model)});
    }
  });
  return stages_;
}

SolveWorkspace::Impl::Impl(const SolveModel& m) : handle(m), model(m.impl()), subject(model.subject) {
  const int nj = model.nj, nc = model.nc, nv = model.nv, nm = model.nm;
  // Buffers.
  for (PoseState* st : {&cur, &trial}) {
    st->q.assign(static_cast<std::size_t>(nc), 0.0);
    st->globals.resize(static_cast<std::size_t>(nj));
    st->axis.assign(static_cast<std::size_t>(nc), Eigen::Vector3d::Zero());
    st->points.assign(model.att_joint.size(), Eigen::Vector3d::Zero());
    st->x.assign(static_cast<std::size_t>(nm), Eigen::Vector3d::Zero());
  }
  prior.assign(static_cast<std::size_t>(nc), 0.0);
  obs.assign(static_cast<std::size_t>(nm), Eigen::Vector3d::Zero());
  valid.assign(static_cast<std::size_t>(nm), 0);
  omega.assign(static_cast<std::size_t>(nm), 0.0);
  H.assign(static_cast<std::size_t>(nv) * nv, 0.0);
  A = H;
  g.assign(static_cast<std::size_t>(nv), 0.0);
  rhs = g;
  delta = g;
  dfix = g;
  hd = g;
  fixed.assign(static_cast<std::size_t>(nv), 0);
  jsoa.assign(3 * static_cast<std::size_t>(nc), 0.0);
  hloc.assign(static_cast<std::size_t>(nv) * static_cast<std::size_t>(nv), 0.0);
  lab.assign(static_cast<std::size_t>(nm), Eigen::Vector3d::Zero());
}

void SolveWorkspace::Impl::evaluate(PoseState& st) const {
  // The model's constants as locals (loads hoisted out of the loops).
  const int nj = model.nj;
  const int nm = model.nm;
  const auto* const att_start = model.att_start.data();
  const auto* const att_marker_index = model.att_marker_index.data();
  const Skeleton& sk = subject->skeleton;
  // FK that also records the world direction of every channel.
  for (int j = 0; j < nj; ++j) {
    const Joint& joint = sk.joint(j);
    const int p = joint.parent;
    const Eigen::Matrix3d rp = p < 0 ? Eigen::Matrix3d::Identity() : st.globals[static_cast<std::size_t>(p)].rotation;
    Eigen::Matrix3d r;
    if (sk.has_pre_rotation(j)) {
      r.noalias() = rp * joint.pre_rotation;
    } else {
      r = rp;
    }
    Eigen::Vector3d t = joint.offset;
    const double* v = st.q.data() + joint.first_channel;
    Eigen::Vector3d* axis = st.axis.data() + joint.first_channel;
    for (int c = 0; c < joint.num_channels(); ++c) {
      const Dof d = joint.channels[static_cast<std::size_t>(c)];
      const int ax = dof_axis(d);
      if (kinrepair::is_rotation(d)) {
        axis[c] = r.col(ax);
        right_multiply_axis_rotation(r, static_cast<Axis>(ax), v[c]);
      } else {
        axis[c] = rp.col(ax);
        t[ax] += v[c];
      }
    }
    RigidTransform& gj = st.globals[static_cast<std::size_t>(j)];
    if (sk.has_post_rotation(j)) {
      gj.rotation.noalias() = r * joint.post_rotation;
    } else {
      gj.rotation = r;
    }
    if (p < 0) {
      gj.translation = t;
    } else {
      gj.translation.noalias() = rp * t;
      gj.translation += st.globals[static_cast<std::size_t>(p)].translation;
    }
  }
  // Skinning.
  auto& points = st.points;
  auto& x = st.x;
  for (int m = 0; m < nm; ++m) {
    const auto& atts = subject->layout.markers[static_cast<std::size_t>(m)].attachments;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int k = att_start[static_cast<std::size_t>(m)]; k < att_start[static_cast<std::size_t>(m) + 1]; ++k) {
      const MarkerAttachment& a = atts[static_cast<std::size_t>(att_marker_index[static_cast<std::size_t>(k)])];
      const RigidTransform& gj = st.globals[static_cast<std::size_t>(a.joint)];
      Eigen::Vector3d& pt = points[static_cast<std::size_t>(k)];
      pt.noalias() = gj.rotation * a.offset;
      pt += gj.translation;
      sum += a.weight * pt;
    }
    x[static_cast<std::size_t>(m)] = sum;
  }
}

double SolveWorkspace::Impl::cost(const PoseState& st, const SolveOptions& o, bool use_prior) {
  // The model's constants as locals (loads hoisted out of the loops).
  const int nm = model.nm;
  const int nv = model.nv;
  const auto* const channel_of_var = model.channel_of_var.data();
  const auto* const is_translation = model.is_translation.data();
  const double s = subject->lab.scale;
  const bool weighted = !o.marker_weights.empty();
  double e = 0.0;
  for (int m = 0; m < nm; ++m) {
    if (!valid[static_cast<std::size_t>(m)]) continue;
    const double wm = weighted ? o.marker_weights[static_cast<std::size_t>(m)] : 1.0;
    const double r = s * (st.x[static_cast<std::size_t>(m)] - obs[static_cast<std::size_t>(m)]).norm();
    e += wm * robust_loss(o.loss, o.loss_scale, r);
  }
  if (use_prior && o.smoothness_weight > 0.0) {
    for (int v = 0; v < nv; ++v) {
      const int c = channel_of_var[static_cast<std::size_t>(v)];
      const double k = is_translation[static_cast<std::size_t>(c)] ? s : 1.0;
      const double d = k * (st.q[static_cast<std::size_t>(c)] - prior[static_cast<std::size_t>(c)]);
      e += o.smoothness_weight * d * d;
    }
  }
  return e;
}

void SolveWorkspace::Impl::build_normal_equations(const SolveOptions& o, bool use_prior) {
  // The model's constants as locals (loads hoisted out of the loops).
  const int nv = model.nv;
  const int nc = model.nc;
  const auto* const cgroup_vars = model.cgroup_vars.data();
  const auto* const cgroup_var_start = model.cgroup_var_start.data();
  const auto* const cgroup_start = model.cgroup_start.data();
  const auto* const cgroup_markers = model.cgroup_markers.data();
  const auto* const group_start = model.group_start.data();
  const auto* const gatt_start = model.gatt_start.data();
  const auto* const gatt = model.gatt.data();
  const auto* const att_marker_index = model.att_marker_index.data();
  const auto* const group_joint = model.group_joint.data();
  const auto* const gch_start = model.gch_start.data();
  const auto* const chain_channel = model.chain_channel.data();
  const auto* const var_of_channel = model.var_of_channel.data();
  const auto* const is_translation = model.is_translation.data();
  const auto* const channel_of_var = model.channel_of_var.data();
  const double s = subject->lab.scale;
  const bool weighted = !o.marker_weights.empty();
  std::fill(H.begin(), H.end(), 0.0);
  std::fill(g.begin(), g.end(), 0.0);
  const std::size_t n = static_cast<std::size_t>(nv);
  double* jx = jsoa.data();
  double* jy = jx + nc;
  double* jz = jy + nc;
  // Markers with the same chain share one dense local block, scattered into H once.
  for (std::size_t cg = 0; cg + 1 < model.cgroup_start.size(); ++cg) {
    const int* vars = cgroup_vars + cgroup_var_start[cg];
    const int k = cgroup_var_start[cg + 1] - cgroup_var_start[cg];
    if (k == 0) continue;
    const std::size_t ku = static_cast<std::size_t>(k);
    std::fill(hloc.begin(), hloc.begin() + static_cast<std::ptrdiff_t>(ku * ku), 0.0);
    bool any = false;
    for (int idx = cgroup_start[cg]; idx < cgroup_start[cg + 1]; ++idx) {
      const int m = cgroup_markers[static_cast<std::size_t>(idx)];
      const std::size_t mu = static_cast<std::size_t>(m);
      if (!valid[mu]) continue;
      const Eigen::Vector3d e = cur.x[mu] - obs[mu];
      // IRLS weight in skeleton units squared (the cost is in metres).
      const double wm = weighted ? o.marker_weights[mu] : 1.0;
      const double w = wm * s * s * robust_weight(o.loss, o.loss_scale, s * e.norm());
      if (w == 0.0) continue;
      any = true;
      // This marker's Jacobian columns (structure of arrays), one per chain variable.
      int col = 0;
      const auto& atts = subject->layout.markers[mu].attachments;
      for (int gi = group_start[mu]; gi < group_start[mu + 1]; ++gi) {
        const std::size_t gu = static_cast<std::size_t>(gi);
        Eigen::Vector3d pw = Eigen::Vector3d::Zero();
        double ww = 0.0;
        for (int q = gatt_start[gu]; q < gatt_start[gu + 1]; ++q) {
          const int ka = gatt[static_cast<std::size_t>(q)];
          const double wa = atts[static_cast<std::size_t>(att_marker_index[static_cast<std::size_t>(ka)])].weight;
          pw += wa * cur.points[static_cast<std::size_t>(ka)];
          ww += wa;
        }
        const Eigen::Vector3d lever = pw - ww * cur.globals[static_cast<std::size_t>(group_joint[gu])].translation;
        for (int q = gch_start[gu]; q < gch_start[gu + 1]; ++q) {
          const std::size_t c = static_cast<std::size_t>(chain_channel[static_cast<std::size_t>(q)]);
          if (var_of_channel[c] < 0) continue;
          const Eigen::Vector3d& ax = cur.axis[c];
          const Eigen::Vector3d jc = is_translation[c] ? Eigen::Vector3d(ww * ax) : Eigen::Vector3d(ax.cross(lever));
          jx[col] = jc.x();
          jy[col] = jc.y();
          jz[col] = jc.z();
          ++col;
        }
      }
      // w J^T e and the lower triangle of w J^T J.
      for (int i = 0; i < k; ++i) {
        const double ax = w * jx[i], ay = w * jy[i], az = w * jz[i];
        g[static_cast<std::size_t>(vars[i])] += ax * e.x() + ay * e.y() + az * e.z();
        double* row = hloc.data() + static_cast<std::size_t>(i) * ku;
        for (int j = 0; j <= i; ++j) row[j] += ax * jx[j] + ay * jy[j] + az * jz[j];
      }
    }
    if (!any) continue;
    for (int i = 0; i < k; ++i) {
      double* row = H.data() + static_cast<std::size_t>(vars[i]) * n;
      const double* src = hloc.data() + static_cast<std::size_t>(i) * ku;
      for (int j = 0; j <= i; ++j) row[vars[j]] += src[j];
    }
  }
  if (use_prior && o.smoothness_weight > 0.0) {
    for (int v = 0; v < nv; ++v) {
      const std::size_t c = static_cast<std::size_t>(channel_of_var[static_cast<std::size_t>(v)]);
      const double k2 = is_translation[c] ? s * s : 1.0;
      H[static_cast<std::size_t>(v) * n + static_cast<std::size_t>(v)] += o.smoothness_weight * k2;
      g[static_cast<std::size_t>(v)] += o.smoothness_weight * k2 * (cur.q[c] - prior[c]);
    }
  }
}

bool SolveWorkspace::Impl::factor() {
  // The model's constants as locals (loads hoisted out of the loops).
  const int nv = model.nv;
  const auto* const anc_start = model.anc_start.data();
  const auto* const anc = model.anc.data();
  const std::size_t n = static_cast<std::size_t>(nv);
  // Leaves first: eliminating a variable only touches pairs of its ancestors, which already couple.
  for (int j = nv - 1; j >= 0; --j) {
    const std::size_t ju = static_cast<std::size_t>(j);
    double d = A[ju * n + ju];
    if (!(d > 0.0) || !std::isfinite(d)) return false;
    d = std::sqrt(d);
    A[ju * n + ju] = d;
    const int b = anc_start[ju], e = anc_start[ju + 1];
    double* row_j = A.data() + ju * n;
    for (int a = b; a < e; ++a) row_j[anc[static_cast<std::size_t>(a)]] /= d;
    for (int a = b; a < e; ++a) {
      const std::size_t i = static_cast<std::size_t>(anc[static_cast<std::size_t>(a)]);
      const double ui = row_j[i];
      if (ui == 0.0) continue;
      double* row_i = A.data() + i * n;
      for (int c = b; c <= a; ++c) {
        const std::size_t k = static_cast<std::size_t>(anc[static_cast<std::size_t>(c)]);
        row_i[k] -= ui * row_j[k];
      }
    }
  }
  return true;
}

void SolveWorkspace::Impl::back_substitute() {
  // The model's constants as locals (loads hoisted out of the loops).
  const int nv = model.nv;
  const auto* const anc_start = model.anc_start.data();
  const auto* const anc = model.anc.data();
  const std::size_t n = static_cast<std::size_t>(nv);
  // U y = rhs (rhs becomes y), from the leaves up.
  for (int j = nv - 1; j >= 0; --j) {
    const std::size_t ju = static_cast<std::size_t>(j);
    const double y = rhs[ju] / A[ju * n + ju];
    rhs[ju] = y;
    for (int a = anc_start[ju]; a < anc_start[ju + 1]; ++a) {
      const std::size_t i = static_cast<std::size_t>(anc[static_cast<std::size_t>(a)]);
      rhs[i] -= A[ju * n + i] * y;
    }
  }
  // U^T delta = y, from the root down.
  for (int j = 0; j < nv; ++j) {
    const std::size_t ju = static_cast<std::size_t>(j);
    double sum = rhs[ju];
    for (int a = anc_start[ju]; a < anc_start[ju + 1]; ++a) {
      const std::size_t i = static_cast<std::size_t>(anc[static_cast<std::size_t>(a)]);
      sum -= A[ju * n + i] * delta[i];
    }
    delta[ju] = sum / A[ju * n + ju];
  }
}

void SolveWorkspace::Impl::sym_multiply(const std::vector<double>& x, std::vector<double>& y,
                                        bool off_diagonal_only) const {
  // The model's constants as locals (loads hoisted out of the loops).
  const int nv = model.nv;
  const auto* const anc_start = model.anc_start.data();
  const auto* const anc = model.anc.data();
  const std::size_t n = static_cast<std::size_t>(nv);
  for (std::size_t j = 0; j < n; ++j) y[j] = off_diagonal_only ? 0.0 : H[j * n + j] * x[j];
  for (std::size_t j = 0; j < n; ++j) {
    const double xj = x[j];
    double sum = 0.0;
    for (int a = anc_start[j]; a < anc_start[j + 1]; ++a) {
      const std::size_t i = static_cast<std::size_t>(anc[static_cast<std::size_t>(a)]);
      const double h = H[j * n + i];
      sum += h * x[i];
      y[i] += h * xj;
    }
    y[j] += sum;
  }
}

FrameSolve solve_frame_impl(SolveWorkspace::Impl& w, std::span<const Eigen::Vector3d> observed_lab,
                            std::span<const std::uint8_t> valid, std::span<const double> initial,
                            std::span<double> solution, const SolveOptions& o, int max_iterations, bool use_prior) {
  // The model's constants as locals (loads hoisted out of the loops).
  const auto* const var_of_channel = w.model.var_of_channel.data();
  const auto* const lo = w.model.lo.data();
  const auto* const hi = w.model.hi.data();
  const auto* const channel_of_var = w.model.channel_of_var.data();
  const auto* const anc_start = w.model.anc_start.data();
  const auto* const anc = w.model.anc.data();
  const auto* const is_translation = w.model.is_translation.data();
  const Subject& subject = *w.subject;
  const std::size_t nc = static_cast<std::size_t>(w.model.nc), n = static_cast<std::size_t>(w.model.nv);
  // Start: the initial pose clamped into the limits (initial may alias solution).
  for (std::size_t c = 0; c < nc; ++c) {
    w.prior[c] = initial[c];
    const bool var = var_of_channel[c] >= 0;
    w.cur.q[c] = var ? std::clamp(initial[c], lo[c], hi[c]) : initial[c];
    w.trial.q[c] = w.cur.q[c];
  }
  FrameSolve out;
  for (int m = 0; m < w.model.nm; ++m) {
    const std::size_t mu = static_cast<std::size_t>(m);
    const bool ok = valid[mu] != 0 && observed_lab[mu].allFinite() &&
                    (o.marker_weights.empty() || o.marker_weights[mu] > 0.0);
    w.valid[mu] = ok ? 1 : 0;
    if (ok) {
      w.obs[mu] = subject.lab.to_skeleton(observed_lab[mu]);
      ++out.valid_markers;
    }
  }
  const double s = subject.lab.scale;
  w.evaluate(w.cur);
  w.cur.cost = w.cost(w.cur, o, use_prior);
  out.solved = out.valid_markers >= o.min_valid_markers && out.valid_markers > 0;
  if (out.solved) {
    w.build_normal_equations(o, use_prior);
    double lambda = o.initial_lambda, nu = 2.0;
    while (out.iterations < max_iterations) {
      ++out.iterations;
      // Active set: channels at a bound whose gradient points outward are held there.
      double max_diag = 0.0;
      for (std::size_t v = 0; v < n; ++v) max_diag = std::max(max_diag, w.H[v * n + v]);
      const double floor = 1e-9 * max_diag + 1e-300;
      for (std::size_t v = 0; v < n; ++v) {
        const std::size_t c = static_cast<std::size_t>(channel_of_var[v]);
        const double q = w.cur.q[c];
        w.fixed[v] = (q <= lo[c] && w.g[v] > 0.0) || (q >= hi[c] && w.g[v] < 0.0);
        w.dfix[v] = 0.0;
      }
      // Solve the damped system; channels whose step would cross a bound are moved onto it and held, and
      // the others re-solved with that displacement (a few passes), so the step is exact within the box.
      bool ok = true;
      for (int pass = 0; pass < 4; ++pass) {
        w.sym_multiply(w.dfix, w.hd, true);  // off-diagonal coupling of the held displacements
        for (std::size_t v = 0; v < n; ++v) {
          const double hv = w.H[v * n + v];
          w.A[v * n + v] = w.fixed[v] ? 1.0 : hv + lambda * std::max(hv, floor);
          w.rhs[v] = w.fixed[v] ? w.dfix[v] : -w.g[v] - w.hd[v];
          for (int a = anc_start[v]; a < anc_start[v + 1]; ++a) {
            const std::size_t i = static_cast<std::size_t>(anc[static_cast<std::size_t>(a)]);
            w.A[v * n + i] = (w.fixed[v] || w.fixed[i]) ? 0.0 : w.H[v * n + i];
          }
        }
        if (!(ok = w.factor())) break;
        w.back_substitute();
        bool crossed = false;
        for (std::size_t v = 0; v < n; ++v) {
          if (w.fixed[v]) continue;
          const std::size_t c = static_cast<std::size_t>(channel_of_var[v]);
          const double q = w.cur.q[c] + w.delta[v];
          if (q < lo[c] || q > hi[c]) {
            w.fixed[v] = 1;
            w.dfix[v] = (q < lo[c] ? lo[c] : hi[c]) - w.cur.q[c];
            crossed = true;
          }
        }
        if (!crossed) break;
      }
      if (!ok) {
        lambda = lambda * nu + 1e-12;
        nu *= 2.0;
        if (lambda > 1e12) break;
        continue;
      }
      // Decrease the quadratic model predicts for this step: -(2 g.delta + delta^T H delta).
      w.sym_multiply(w.delta, w.hd, false);
      double predicted = 0.0;
      for (std::size_t v = 0; v < n; ++v) predicted -= w.delta[v] * (2.0 * w.g[v] + w.hd[v]);
      // Projected step.
      double step = 0.0;
      for (std::size_t v = 0; v < n; ++v) {
        const std::size_t c = static_cast<std::size_t>(channel_of_var[v]);
        const double q = std::clamp(w.cur.q[c] + w.delta[v], lo[c], hi[c]);
        w.trial.q[c] = q;
        step = std::max(step, std::abs(q - w.cur.q[c]) * (is_translation[c] ? s : 1.0));
      }
      if (step < o.step_tolerance) {
        out.converged = true;
        break;
      }
      w.evaluate(w.trial);
      w.trial.cost = w.cost(w.trial, o, use_prior);
      if (w.trial.cost < w.cur.cost) {
        // Accepted: Nielsen's damping update from the gain ratio (actual / predicted decrease).
        const double decrease = w.cur.cost - w.trial.cost;
        const double rho = predicted > 0.0 ? decrease / predicted : 1.0;
        const double t = 2.0 * rho - 1.0;
        lambda = std::max(lambda * std::max(1.0 / 3.0, 1.0 - t * t * t), 1e-12);
        nu = 2.0;
        std::swap(w.cur, w.trial);
        if (decrease < o.cost_tolerance * std::max(w.trial.cost, 1e-300)) {
          out.converged = true;
          break;
        }
        w.build_normal_equations(o, use_prior);
      } else {
        lambda *= nu;
        nu *= 2.0;
        // No step lowers the cost even with huge damping: a (constrained) minimum.
        if (lambda > 1e12) {
          out.converged = true;
          break;
        }
      }
    }
  }
  // Result and its marker RMS in metres.
  for (std::size_t c = 0; c < nc; ++c) solution[c] = w.cur.q[c];
  double sum = 0.0;
  for (int m = 0; m < w.model.nm; ++m)
    if (w.valid[static_cast<std::size_t>(m)])
      sum += (w.cur.x[static_cast<std::size_t>(m)] - w.obs[static_cast<std::size_t>(m)]).squaredNorm();
  out.rms = out.valid_markers > 0 ? s * std::sqrt(sum / out.valid_markers) : 0.0;
  out.cost = w.cur.cost;
  return out;
}

// ---- SolveModel ----

SolveModel::SolveModel(const Subject& subject, const SolveOptions& options)
    : impl_(std::make_shared<const Impl>(subject, options.frozen_channels)) {}

const Subject& SolveModel::subject() const { return *impl_->subject; }
const std::vector<int>& SolveModel::frozen_channels() const { return impl_->frozen; }
int SolveModel::num_channels() const { return impl_->nc; }
int SolveModel::num_variables() const { return impl_->nv; }
int SolveModel::num_markers() const { return impl_->nm; }

// ---- SolveWorkspace ----

SolveWorkspace::SolveWorkspace(const SolveModel& model) : impl_(std::make_unique<Impl>(model)) {}
SolveWorkspace::SolveWorkspace(const Subject& subject, const SolveOptions& options)
    : SolveWorkspace(SolveModel(subject, options)) {}
SolveWorkspace::~SolveWorkspace() = default;
SolveWorkspace::SolveWorkspace(SolveWorkspace&&) noexcept = default;
SolveWorkspace& SolveWorkspace::operator=(SolveWorkspace&&) noexcept = default;

const Subject& SolveWorkspace::subject() const { return *impl_->subject; }
const SolveModel& SolveWorkspace::model() const { return impl_->handle; }

void SolveWorkspace::evaluate(std::span<const double> pose) {
  Impl& w = *impl_;
  if (pose.size() != static_cast<std::size_t>(w.model.nc))
    throw Error(fmt::format("solver: pose has {} values, the skeleton {} channels", pose.size(), w.model.nc));
  std::copy(pose.begin(), pose.end(), w.cur.q.begin());
  w.evaluate(w.cur);
  for (int m = 0; m < w.model.nm; ++m)
    w.lab[static_cast<std::size_t>(m)] = w.subject->lab.to_lab(w.cur.x[static_cast<std::size_t>(m)]);
}

const RigidTransform* SolveWorkspace::globals() const { return impl_->cur.globals.data(); }
const Eigen::Vector3d* SolveWorkspace::markers_lab() const { return impl_->lab.data(); }

void SolveWorkspace::marker_jacobian(std::span<const double> pose, Eigen::MatrixXd& out) {
  evaluate(pose);
  Impl& w = *impl_;
  out.setZero(3 * w.model.nm, w.model.nc);
  const Eigen::Matrix3d to_lab = w.subject->lab.scale * w.subject->lab.rotation;
  for (int m = 0; m < w.model.nm; ++m) {
    const auto& atts = w.subject->layout.markers[static_cast<std::size_t>(m)].attachments;
    for (int gi = w.model.group_start[static_cast<std::size_t>(m)]; gi < w.model.group_start[static_cast<std::size_t>(m) + 1]; ++gi) {
      const std::size_t gu = static_cast<std::size_t>(gi);
      Eigen::Vector3d pw = Eigen::Vector3d::Zero();
      double ww = 0.0;
      for (int q = w.model.gatt_start[gu]; q < w.model.gatt_start[gu + 1]; ++q) {
        const int ka = w.model.gatt[static_cast<std::size_t>(q)];
        const double wa = atts[static_cast<std::size_t>(w.model.att_marker_index[static_cast<std::size_t>(ka)])].weight;
        pw += wa * w.cur.points[static_cast<std::size_t>(ka)];
        ww += wa;
      }
      const Eigen::Vector3d lever = pw - ww * w.cur.globals[static_cast<std::size_t>(w.model.group_joint[gu])].translation;
      for (int q = w.model.gch_start[gu]; q < w.model.gch_start[gu + 1]; ++q) {
        const int c = w.model.chain_channel[static_cast<std::size_t>(q)];
        const Eigen::Vector3d& ax = w.cur.axis[static_cast<std::size_t>(c)];
        const Eigen::Vector3d col = w.model.is_translation[static_cast<std::size_t>(c)] ? Eigen::Vector3d(ww * ax)
                                                                                  : Eigen::Vector3d(ax.cross(lever));
        out.block<3, 1>(3 * m, c) = to_lab * col;
      }
    }
  }
}

Eigen::Matrix3d attachment_offset_jacobian(const Subject& subject, const RigidTransform* globals, int marker,
                                           int attachment) {
  const MarkerAttachment& a =
      subject.layout.markers[static_cast<std::size_t>(marker)].attachments[static_cast<std::size_t>(attachment)];
  return subject.lab.scale * a.weight * (subject.lab.rotation * globals[a.joint].rotation);
}

// ---- initial pose ----

void initial_pose(const Subject& subject, std::span<const Eigen::Vector3d> observed_lab,
                  std::span<const std::uint8_t> valid, std::span<double> out, SolveWorkspace& workspace) {
  SolveWorkspace::Impl& w = workspace.impl();
  if (&subject != w.subject) throw Error("initial_pose: the workspace was built for another subject");
  if (observed_lab.size() != static_cast<std::size_t>(w.model.nm) || valid.size() != static_cast<std::size_t>(w.model.nm) ||
      out.size() != static_cast<std::size_t>(w.model.nc))
    throw Error("initial_pose: observed / valid / out sizes do not match the subject");
  const std::size_t nc = static_cast<std::size_t>(w.model.nc);
  // Rest pose within the limits.
  for (std::size_t c = 0; c < nc; ++c) w.cur.q[c] = std::clamp(0.0, w.model.lo[c], w.model.hi[c]);
  w.evaluate(w.cur);
  // Weighted rigid fit of the rest markers onto the observed ones (skeleton space).
  double wsum = 0.0;
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  int count = 0;
  for (int m = 0; m < w.model.nm; ++m) {
    const std::size_t mu = static_cast<std::size_t>(m);
    if (!valid[mu] || !observed_lab[mu].allFinite()) continue;
    w.obs[mu] = subject.lab.to_skeleton(observed_lab[mu]);
    const double wm = 1.0 / ((1.0 + w.model.marker_depth[mu]) * (1.0 + w.model.marker_depth[mu]));
    w.omega[mu] = wm;
    ca += wm * w.cur.x[mu];
    cb += wm * w.obs[mu];
    wsum += wm;
    ++count;
  }
  if (count > 0) {
    ca /= wsum;
    cb /= wsum;
    Eigen::Matrix3d rot = Eigen::Matrix3d::Identity();
    if (count >= 3) {
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (int m = 0; m < w.model.nm; ++m) {
        const std::size_t mu = static_cast<std::size_t>(m);
        if (!valid[mu] || !observed_lab[mu].allFinite()) continue;
        cov += w.omega[mu] * (w.cur.x[mu] - ca) * (w.obs[mu] - cb).transpose();
      }
      const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
      Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
      d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
      rot = svd.matrixV() * d * svd.matrixU().transpose();
    }
    // Root rotation channels (three Euler axes, none frozen) take the fitted rotation.
    const Joint& root = subject.skeleton.joint(0);
    EulerOrder order{};
    int rot_channels[3] = {-1, -1, -1};
    int nrot = 0;
    bool frozen = false;
    for (int c = 0; c < root.num_channels(); ++c) {
      const Dof dof = root.channels[static_cast<std::size_t>(c)];
      if (!is_rotation(dof)) continue;
      if (nrot < 3) {
        order[static_cast<std::size_t>(nrot)] = static_cast<Axis>(dof_axis(dof));
        rot_channels[nrot] = root.first_channel + c;
      }
      ++nrot;
      frozen = frozen || w.model.var_of_channel[static_cast<std::size_t>(root.first_channel + c)] < 0;
    }
    const RigidTransform& g0 = w.cur.globals[0];
    if (count >= 3 && nrot == 3 && !frozen && is_valid_euler_order(order)) {
      const Eigen::Matrix3d e = root.pre_rotation.transpose() * rot * g0.rotation * root.post_rotation.transpose();
      const Eigen::Vector3d near(w.cur.q[static_cast<std::size_t>(rot_channels[0])],
                                 w.cur.q[static_cast<std::size_t>(rot_channels[1])],
                                 w.cur.q[static_cast<std::size_t>(rot_channels[2])]);
      const Eigen::Vector3d angles = matrix_to_euler(e, order, &near);
      for (int i = 0; i < 3; ++i) w.cur.q[static_cast<std::size_t>(rot_channels[i])] = angles[i];
    } else {
      rot.setIdentity();
    }
    // Root translation channels move the root origin to where the fit puts it.
    const Eigen::Vector3d origin = rot * (g0.translation - ca) + cb;
    for (int c = 0; c < root.num_channels(); ++c) {
      const Dof dof = root.channels[static_cast<std::size_t>(c)];
      const std::size_t ch = static_cast<std::size_t>(root.first_channel + c);
      if (is_translation(dof) && w.model.var_of_channel[ch] >= 0) w.cur.q[ch] += origin[dof_axis(dof)] - g0.translation[dof_axis(dof)];
    }
  }
  for (std::size_t c = 0; c < nc; ++c) out[c] = std::clamp(w.cur.q[c], w.model.lo[c], w.model.hi[c]);
}

// ---- solve_frame ----

FrameSolve solve_frame(const Subject& subject, std::span<const Eigen::Vector3d> observed_lab,
                       std::span<const std::uint8_t> valid, std::span<const double> initial,
                       std::span<double> solution, const SolveOptions& options, SolveWorkspace& workspace) {
  SolveWorkspace::Impl& w = workspace.impl();
  if (&subject != w.subject) throw Error("solve_frame: the workspace was built for another subject");
  if (options.frozen_channels != w.model.frozen)
    throw Error("solve_frame: the workspace was built with other frozen channels");
  if (observed_lab.size() != static_cast<std::size_t>(w.model.nm) || valid.size() != static_cast<std::size_t>(w.model.nm))
    throw Error(fmt::format("solve_frame: {} observed positions and {} flags for {} layout markers",
                            observed_lab.size(), valid.size(), w.model.nm));
  if (initial.size() != static_cast<std::size_t>(w.model.nc) || solution.size() != static_cast<std::size_t>(w.model.nc))
    throw Error(fmt::format("solve_frame: initial ({}) and solution ({}) must have {} channels", initial.size(),
                            solution.size(), w.model.nc));
  if (!options.marker_weights.empty() && options.marker_weights.size() != static_cast<std::size_t>(w.model.nm))
    throw Error(fmt::format("solve_frame: {} marker weights for {} layout markers", options.marker_weights.size(),
                            w.model.nm));
  return solve_frame_impl(w, observed_lab, valid, initial, solution, options, options.max_iterations, true);
}

}  // namespace kinrepair
