// The fill of one interval (Algorithm 2) and the interval finder: the Hermite blend of the offsets
// between the reference's rebuilt marker X̂ and the observed X at the interval's borders.
#include <algorithm>

#include "repair/fill_steps.h"

namespace kinrepair {

Eigen::Vector3d hermite(BlendKind kind, double t, double span, const Eigen::Vector3d& p0, const Eigen::Vector3d& v0,
                        const Eigen::Vector3d& p1, const Eigen::Vector3d& v1) {
  const double u = t / span;
  const double u2 = u * u, u3 = u2 * u;
  if (kind == BlendKind::kQuintic) {
    const double u4 = u3 * u, u5 = u4 * u;
    const double h0 = 1 - 10 * u3 + 15 * u4 - 6 * u5;
    const double h1 = u - 6 * u3 + 8 * u4 - 3 * u5;
    const double h4 = -4 * u3 + 7 * u4 - 3 * u5;
    const double h5 = 10 * u3 - 15 * u4 + 6 * u5;
    return h0 * p0 + h1 * span * v0 + h4 * span * v1 + h5 * p1;
  }
  const double h00 = 2 * u3 - 3 * u2 + 1;
  const double h10 = u3 - 2 * u2 + u;
  const double h01 = -2 * u3 + 3 * u2;
  const double h11 = u3 - u2;
  return h00 * p0 + h10 * span * v0 + h01 * p1 + h11 * span * v1;
}

const char* interval_reason_name(IntervalReason r) {
  switch (r) {
    case IntervalReason::kMissing: return "missing";
    case IntervalReason::kFarFromReference: return "far-from-reference";
    case IntervalReason::kJointDisagreement: return "joint-disagreement";
    case IntervalReason::kRelabelled: return "relabelled";
  }
  return "?";
}

const char* blend_name(BlendKind b) {
  switch (b) {
    case BlendKind::kCubic: return "kinematic-cubic";
    case BlendKind::kQuintic: return "kinematic-quintic";
    case BlendKind::kNone: return "reference";
  }
  return "?";
}

std::vector<RepairInterval> make_intervals(const FrameGrid<std::uint8_t>& bad, const FrameGrid<std::uint8_t>& reason,
                                           const FrameGrid<std::uint8_t>& observed_valid,
                                           const std::vector<int>& take_column, const IntervalFillOptions& options) {
  const int m = static_cast<int>(take_column.size());
  const int n = bad.num_frames();
  std::vector<RepairInterval> out;
  for (int k = 0; k < m; ++k) {
    if (take_column[k] < 0) continue;
    std::vector<RepairInterval> runs;
    for (int f = 0; f < n;) {
      if (!bad(f, k)) {
        ++f;
        continue;
      }
      int e = f;
      while (e + 1 < n && bad(e + 1, k)) ++e;
      RepairInterval r;
      r.marker = take_column[k];
      r.first = std::max(0, f - options.padding_frames);
      r.last = std::min(n - 1, e + options.padding_frames);
      if (!runs.empty() && r.first - runs.back().last - 1 <= options.merge_gap_frames) {
        runs.back().last = r.last;
      } else {
        runs.push_back(r);
      }
      f = e + 1;
    }
    for (auto& r : runs) {
      std::uint8_t best = 255;
      int missing = 0;
      for (int f = r.first; f <= r.last; ++f) {
        if (bad(f, k)) best = std::min(best, reason(f, k));
        if (!observed_valid(f, k)) ++missing;
      }
      r.reason = static_cast<IntervalReason>(best == 255 ? 0 : best);
      r.frames_missing = missing;
      out.push_back(r);
    }
  }
  std::sort(out.begin(), out.end(), [](const RepairInterval& a, const RepairInterval& b) {
    return a.marker != b.marker ? a.marker < b.marker : a.first < b.first;
  });
  return out;
}

void fill_interval(const MarkerTake& input, const std::vector<Eigen::Vector3d>& rebuilt, int column,
                   const std::vector<std::uint8_t>& bad_column, RepairInterval& interval,
                   const IntervalFillOptions& options, double rate, MarkerTake& out,
                   const std::vector<Eigen::Matrix3d>* joint_rotation) {
  const int n = input.num_frames();
  // A frame that can serve as a border: observed and not marked.
  auto good = [&](int f) { return f >= 0 && f < n && input.valid(f, column) && !bad_column[f]; };
  // Offsets D = X̂ - X, in the marker's joint frame when its rotations are given: what the reference gets
  // wrong at the borders (the subject's marker placement, a joint's twist) is fixed to the bone, and a
  // blend in lab axes would keep it pointing the same way while the limb turns through the interval.
  auto offset = [&](int f) -> Eigen::Vector3d {
    const Eigen::Vector3d d = rebuilt[f] - input.position(f, column);
    return joint_rotation ? Eigen::Vector3d((*joint_rotation)[f].transpose() * d) : d;
  };
  auto to_lab = [&](int f, const Eigen::Vector3d& d) -> Eigen::Vector3d {
    return joint_rotation ? Eigen::Vector3d((*joint_rotation)[f] * d) : d;
  };

  // Border search: among the good frames up to search_window further out, the one where X and X̂ move
  // most alike (smallest velocity offset); the nearest on ties.
  auto velocity_mismatch = [&](int f, int dir) {
    const int g = f - dir;  // the neighbour further out
    if (!good(g)) return 1e9;
    return (offset(f) - offset(g)).norm();
  };
  int b0 = interval.first - 1, b1 = interval.last + 1;
  if (options.blend != BlendKind::kNone && options.search_window > 0) {
    if (good(b0)) {
      double best = velocity_mismatch(b0, 1);
      for (int f = b0 - 1; f >= interval.first - 1 - options.search_window && good(f); --f) {
        const double v = velocity_mismatch(f, 1);
        if (v < best) best = v, b0 = f;
      }
    }
    if (good(b1)) {
      double best = velocity_mismatch(b1, -1);
      for (int f = b1 + 1; f <= interval.last + 1 + options.search_window && good(f); ++f) {
        const double v = velocity_mismatch(f, -1);
        if (v < best) best = v, b1 = f;
      }
    }
  }
  const bool has_start = good(b0), has_end = good(b1);
  if (has_start) interval.first = b0 + 1;
  if (has_end) interval.last = b1 - 1;

  if (options.blend == BlendKind::kNone) {
    for (int f = interval.first; f <= interval.last; ++f) out.set(f, column, rebuilt[f]);
    return;
  }
  const double vmax = rate > 0 ? options.max_velocity_offset_m_per_s / rate : options.max_velocity_offset_m_per_s;
  auto clamp_velocity = [vmax](Eigen::Vector3d v) { return v.cwiseMax(-vmax).cwiseMin(vmax); };
  // Velocity offset at a border: central difference over two frames outward (Algorithm 2), one frame
  // when only that exists, 0 when none.
  auto border_velocity = [&](int f, int dir) -> Eigen::Vector3d {  // dir: -1 start border, +1 end border
    if (good(f + 2 * dir) && good(f + dir)) return clamp_velocity(0.5 * dir * (offset(f + 2 * dir) - offset(f)));
    if (good(f + dir)) return clamp_velocity(dir * (offset(f + dir) - offset(f)));
    return Eigen::Vector3d::Zero();
  };
  if (!has_start && !has_end) {
    for (int f = interval.first; f <= interval.last; ++f) out.set(f, column, rebuilt[f]);
    return;
  }
  if (!has_start || !has_end) {  // at a clip end: the one border's offset, held
    const Eigen::Vector3d p = offset(has_start ? b0 : b1);
    for (int f = interval.first; f <= interval.last; ++f) out.set(f, column, rebuilt[f] - to_lab(f, p));
    return;
  }
  const Eigen::Vector3d p0 = offset(b0), p1 = offset(b1);
  const Eigen::Vector3d v0 = border_velocity(b0, -1), v1 = border_velocity(b1, +1);
  const double span = b1 - b0;
  // Short intervals: the real trajectory's own Hermite interpolation between the borders is more exact
  // than a reference a few cm off the path; blend towards it, fully at 1 frame, not at all from
  // interpolate_frames frames on (chosen on the evaluation suite, docs/notes/repair-experiments.md).
  const int length = b1 - b0 - 1;
  const double w = options.interpolate_frames > 0
                       ? std::max(0.0, 1.0 - static_cast<double>(length - 1) / options.interpolate_frames)
                       : 0.0;
  Eigen::Vector3d x0 = input.position(b0, column), x1 = input.position(b1, column), xv0 = Eigen::Vector3d::Zero(),
                  xv1 = Eigen::Vector3d::Zero();
  if (w > 0.0) {
    if (good(b0 - 1)) xv0 = x0 - input.position(b0 - 1, column);
    if (good(b1 + 1)) xv1 = input.position(b1 + 1, column) - x1;
  }
  for (int f = interval.first; f <= interval.last; ++f) {
    Eigen::Vector3d p = rebuilt[f] - to_lab(f, hermite(options.blend, f - b0, span, p0, v0, p1, v1));
    if (w > 0.0) p = (1.0 - w) * p + w * hermite(BlendKind::kCubic, f - b0, span, x0, xv0, x1, xv1);
    out.set(f, column, p);
  }
}

std::vector<std::string> evidence_names(std::uint32_t evidence) {
  static constexpr const char* kNames[] = {"missing", "jump", "rigid-distance", "swap", "far-from-model", "outlier"};
  std::vector<std::string> out;
  for (std::uint32_t b = 0; b < std::size(kNames); ++b)
    if (evidence & (1u << b)) out.emplace_back(kNames[b]);
  return out;
}

}  // namespace kinrepair
