// The robust-solve kinematic reference (see repair/reference.h).
#include "kinrepair/repair/reference.h"
#include "repair/reference_steps.h"

#include <algorithm>
#include <optional>
#include <atomic>
#include <cmath>
#include <numbers>
#include <thread>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <fmt/format.h>

#include "kinrepair/core/error.h"
#include "kinrepair/fill/fill.h"
#include "kinrepair/skeleton/forward_kinematics.h"
#include "kinrepair/subject/skinning.h"

namespace kinrepair {
namespace {

// One sample fill_hidden_markers puts back: row of `part`, layout marker, position.
struct HiddenFill {
  int row, marker;
  Eigen::Vector3d position;
};

// RobustSolveOptions::hidden_fill_max_s: for each joint, in the frames where fewer than min_own of its own
// markers of `cleaned` (layout order) are in view, its own missing markers at their validated spline or
// PCA fill, for `part` (row i is frame frames[i] of `cleaned`; the fills go in after `part` is made, so
// that `cleaned` and `part` are not held together). Each (row, marker) comes at most once.
std::vector<HiddenFill> fill_hidden_markers(const Subject& subject, const MarkerTake& cleaned,
                                            const std::vector<int>& frames, int min_own,
                                            const RobustSolveOptions& options) {
  const int n = cleaned.num_frames();
  const int m = subject.layout.num_markers();
  const int nj = subject.skeleton.num_joints();
  const std::vector<int> joint = subject.layout.main_joints();
  const int max_frames = std::max(1, static_cast<int>(options.hidden_fill_max_s * (cleaned.rate > 0 ? cleaned.rate : 120.0)));
  // Validation on the nearest seen spans up to two gap lengths out, as the repair's limb check does.
  constexpr int kSearchLengths = 2;
  std::vector<HiddenFill> out;
  std::vector<int> row(static_cast<std::size_t>(n));
  for (int t = 0; t < nj; ++t) {
    std::vector<int> own;
    for (int k = 0; k < m; ++k)
      if (joint[k] == t) own.push_back(k);
    if (own.empty()) continue;
    // The row of `part` of each frame where the joint is short of its markers, -1 elsewhere.
    std::fill(row.begin(), row.end(), -1);
    for (std::size_t i = 0; i < frames.size(); ++i) {
      int seen = 0;
      for (int k : own) seen += cleaned.valid(frames[i], k);
      if (seen < min_own) row[frames[i]] = static_cast<int>(i);
    }
    // Each gap of those markers that is short enough and reaches such a frame, at the fill that
    // validates best, when it validates within hidden_fill_max_error_m.
    for (int k : own) {
      for (const Gap& gap : find_gaps(cleaned, k)) {
        const int f = gap.first, e = gap.last;
        const bool needed = std::any_of(row.begin() + f, row.begin() + e + 1, [](int r) { return r >= 0; });
        if (needed && e - f + 1 <= max_frames) {
          // The spline from the marker's own path; PCA from every marker in view, tried with the
          // markers lost with this one hidden too (a torso's or a limb's markers often go together).
          FillOptions spline, pca;
          pca.fill_edges = true;
          pca.pca_span_window_frames = options.hidden_fill_pca_window_lengths * (e - f + 1) + options.hidden_fill_pca_window_frames;
          const double spline_error = fill_validation_error(cleaned, k, f, e, FillMethod::kSpline, spline, kSearchLengths);
          const bool spline_good = spline_error >= 0 && spline_error < options.hidden_fill_spline_good_m;
          const double pca_error = options.hidden_fill_pca && !spline_good &&
                                           e - f + 1 <= options.hidden_fill_pca_max_s * (cleaned.rate > 0 ? cleaned.rate : 120.0)
                                       ? fill_validation_error(cleaned, k, f, e, FillMethod::kPca, pca, kSearchLengths, true)
                                       : -1.0;
          const bool use_pca = pca_error >= 0 && (spline_error < 0 || pca_error < spline_error);
          const double error = use_pca ? pca_error : spline_error;
          const SpanFill fill = error >= 0 && error <= options.hidden_fill_max_error_m
                                    ? fill_span(cleaned, k, f, e, use_pca ? FillMethod::kPca : FillMethod::kSpline,
                                                use_pca ? pca : spline)
                                    : SpanFill{};
          for (int g = f; fill.filled && g <= e; ++g)
            if (row[g] >= 0) out.push_back({row[g], k, fill.positions[g - f]});
        }
      }
    }
  }
  return out;
}

int resolve_threads(int n) {
  return n > 0 ? n : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

// Runs body(first, last) over [0, n) in fixed blocks on `threads` threads. The result of each frame
// depends only on that frame, so the split does not change it.
template <typename Body>
void parallel_frames(int n, int threads, Body&& body) {
  tbb::task_arena arena(resolve_threads(threads));
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, n, 256),
                      [&](const tbb::blocked_range<int>& r) { body(r.begin(), r.end()); });
  });
}

}  // namespace

JointTrajectory joint_trajectory(const Skeleton& skeleton, const Motion& motion) {
  const int nj = skeleton.num_joints();
  const std::vector<RigidTransform> globals = forward_kinematics(skeleton, motion);
  JointTrajectory t(motion.num_frames, nj);
  for (int f = 0; f < motion.num_frames; ++f)
    std::copy_n(globals.data() + static_cast<std::size_t>(f) * nj, nj, t.whole_frame(f));
  return t;
}

MarkerTake rebuild_markers(const Subject& subject, const JointTrajectory& trajectory, double rate) {
  const int m = subject.layout.num_markers();
  MarkerTake out(trajectory.num_frames(), m);
  for (int k = 0; k < m; ++k) out.labels[k] = subject.layout.markers[static_cast<std::size_t>(k)].label;
  out.rate = rate;
  std::vector<RigidTransform> row(static_cast<std::size_t>(trajectory.num_joints()));
  for (int f = 0; f < trajectory.num_frames(); ++f) {
    trajectory.get_frame(f, row.data());
    skin_markers(subject, row.data(), &out.position(f, 0));
  }
  std::fill(out.valid_mask().begin(), out.valid_mask().end(), std::uint8_t{1});
  return out;
}

namespace {
// MarkerDistanceRanges over num_frames poses, `globals(f)` giving frame f's joint transforms.
template <typename Globals>
MarkerDistanceRanges distance_ranges(const Subject& subject, int num_frames, Globals globals) {
  const int m = subject.layout.num_markers();
  MarkerDistanceRanges r;
  r.num_markers = m;
  r.lo.assign(static_cast<std::size_t>(m) * m, std::numeric_limits<float>::infinity());
  r.hi.assign(static_cast<std::size_t>(m) * m, -std::numeric_limits<float>::infinity());
  std::vector<Eigen::Vector3d> x(static_cast<std::size_t>(m));
  for (int f = 0; f < num_frames; ++f) {
    skin_markers(subject, globals(f), x.data());
    for (int a = 0; a < m; ++a) {
      for (int b = a + 1; b < m; ++b) {
        const float d = static_cast<float>((x[a] - x[b]).norm());
        const std::size_t i = static_cast<std::size_t>(a) * m + b;
        r.lo[i] = std::min(r.lo[i], d);
        r.hi[i] = std::max(r.hi[i], d);
      }
    }
  }
  for (int a = 0; a < m; ++a) {
    for (int b = a + 1; b < m; ++b) {
      r.lo[static_cast<std::size_t>(b) * m + a] = r.lo[static_cast<std::size_t>(a) * m + b];
      r.hi[static_cast<std::size_t>(b) * m + a] = r.hi[static_cast<std::size_t>(a) * m + b];
    }
  }
  return r;
}
}  // namespace

MarkerDistanceRanges MarkerDistanceRanges::from_trajectory(const Subject& subject, const JointTrajectory& trajectory) {
  std::vector<RigidTransform> g(static_cast<std::size_t>(trajectory.num_joints()));
  return distance_ranges(subject, trajectory.num_frames(), [&](int f) {
    trajectory.get_frame(f, g.data());
    return static_cast<const RigidTransform*>(g.data());
  });
}

MarkerDistanceRanges MarkerDistanceRanges::from_motion(const Subject& subject, const Motion& motion) {
  std::vector<RigidTransform> g(static_cast<std::size_t>(subject.skeleton.num_joints()));
  return distance_ranges(subject, motion.num_frames, [&](int f) {
    forward_kinematics(subject.skeleton, motion.frame(f), g.data());
    return static_cast<const RigidTransform*>(g.data());
  });
}

std::vector<std::uint8_t> jump_suspects(const Subject& subject, const std::vector<Eigen::Vector3d>& observed,
                                        const std::vector<std::uint8_t>& valid, int num_frames, double rate,
                                        const OutlierOptions& options) {
  const int m = subject.layout.num_markers();
  const int n = num_frames;
  if (observed.size() != static_cast<std::size_t>(n) * m || valid.size() != observed.size()) {
    throw Error("jump_suspects: observed/valid sizes do not match frames x markers");
  }
  std::vector<std::uint8_t> suspect(valid.size(), 0);
  if (!(options.jump_m > 0.0) || n < 2) return suspect;
  // Each marker's joint: its attachment of largest weight; the other markers on that joint are its group
  // (measured on the suite against single-joint markers only: better on HDM05, whose subject blends
  // many markers over two joints, about the same on 135_02; docs/notes/repair-experiments.md).
  const std::vector<int> joint = subject.layout.main_joints();
  const int max_frames = std::max(1, static_cast<int>(std::lround(options.jump_max_s * (rate > 0 ? rate : 120.0))));
  auto at = [m](int f, int k) { return static_cast<std::size_t>(f) * m + k; };
  std::vector<double> dx[3];
  for (int k = 0; k < m; ++k) {
    bool on = false;
    int since = 0, seen = 0;  // seen: valid frames in a row before f
    for (int f = 0; f < n; ++f, ++seen) {
      if (!valid[at(f, k)]) {
        on = false;
        seen = -1;
        continue;
      }
      // A jump right after a gap may leave a sample that was itself off (a spike as the marker came
      // back): it turns the marker suspect only after two sound frames.
      if (f > 0 && valid[at(f - 1, k)] && (on || seen >= 2)) {
        for (auto& d : dx) d.clear();
        for (int q = 0; q < m; ++q) {
          if (q == k || joint[k] < 0 || joint[q] != joint[k] || !valid[at(f, q)] || !valid[at(f - 1, q)]) continue;
          const Eigen::Vector3d d = observed[at(f, q)] - observed[at(f - 1, q)];
          for (int c = 0; c < 3; ++c) dx[c].push_back(d(c));
        }
        if (dx[0].size() >= 3) {
          Eigen::Vector3d median;
          for (int c = 0; c < 3; ++c) {
            auto mid = dx[c].begin() + static_cast<std::ptrdiff_t>(dx[c].size() / 2);
            std::nth_element(dx[c].begin(), mid, dx[c].end());
            median(c) = *mid;
          }
          const Eigen::Vector3d own = observed[at(f, k)] - observed[at(f - 1, k)];
          if ((own - median).norm() > options.jump_m) {
            on = !on;
            since = 0;
          }
        }
      }
      if (on && ++since > max_frames) on = false;
      suspect[at(f, k)] = on;
    }
  }
  return suspect;
}

int remove_outlier_markers(const MarkerDistanceRanges& ranges, const std::vector<Eigen::Vector3d>& observed,
                           std::vector<std::uint8_t>& valid, int num_frames, const OutlierOptions& options,
                           int num_threads, const std::vector<std::uint8_t>* suspect) {
  const int m = ranges.num_markers;
  if (observed.size() != static_cast<std::size_t>(num_frames) * m || valid.size() != observed.size() ||
      (suspect != nullptr && suspect->size() != valid.size())) {
    throw Error("remove_outlier_markers: observed/valid sizes do not match frames x markers");
  }
  // Widened bounds, once.
  std::vector<float> lo(ranges.lo.size()), hi(ranges.hi.size());
  for (std::size_t i = 0; i < lo.size(); ++i) {
    if (!(ranges.lo[i] <= ranges.hi[i])) {  // never seen together: no constraint
      lo[i] = -1.0f;
      hi[i] = std::numeric_limits<float>::infinity();
      continue;
    }
    const float margin = static_cast<float>(options.margin_fraction) * (ranges.hi[i] - ranges.lo[i]) +
                         static_cast<float>(options.margin_m);
    lo[i] = ranges.lo[i] - margin;
    hi[i] = ranges.hi[i] + margin;
  }
  std::atomic<int> removed{0};
  parallel_frames(num_frames, num_threads, [&](int first, int last) {
    std::vector<int> count(static_cast<std::size_t>(m));
    std::vector<float> excess(static_cast<std::size_t>(m));
    std::vector<float> dist(static_cast<std::size_t>(m) * m);
    int local_removed = 0;
    for (int f = first; f < last; ++f) {
      const Eigen::Vector3d* x = observed.data() + static_cast<std::size_t>(f) * m;
      std::uint8_t* v = valid.data() + static_cast<std::size_t>(f) * m;
      for (int a = 0; a < m; ++a) {
        if (!v[a]) continue;
        for (int b = a + 1; b < m; ++b) {
          if (v[b]) dist[static_cast<std::size_t>(a) * m + b] = static_cast<float>((x[a] - x[b]).norm());
        }
      }
      for (;;) {
        std::fill(count.begin(), count.end(), 0);
        std::fill(excess.begin(), excess.end(), 0.0f);
        bool any = false;
        for (int a = 0; a < m; ++a) {
          if (!v[a]) continue;
          for (int b = a + 1; b < m; ++b) {
            if (!v[b]) continue;
            const std::size_t i = static_cast<std::size_t>(a) * m + b;
            const float d = dist[i];
            const float e = d < lo[i] ? lo[i] - d : (d > hi[i] ? d - hi[i] : 0.0f);
            if (e > 0.0f) {
              ++count[a];
              ++count[b];
              excess[a] += e;
              excess[b] += e;
              any = true;
            }
          }
        }
        if (!any) break;
        const std::uint8_t* s = suspect != nullptr ? suspect->data() + static_cast<std::size_t>(f) * m : nullptr;
        auto rank = [&](int a) { return s != nullptr && s[a] ? 1 : 0; };
        int worst = -1;
        for (int a = 0; a < m; ++a) {
          if (count[a] == 0) continue;
          if (worst < 0 || rank(a) > rank(worst) ||
              (rank(a) == rank(worst) &&
               (count[a] > count[worst] || (count[a] == count[worst] && excess[a] > excess[worst])))) {
            worst = a;
          }
        }
        v[worst] = 0;
        ++local_removed;
      }
    }
    removed += local_removed;
  });
  return removed.load();
}

namespace {

// Savitzky-Golay weights: row s + h holds the weights that evaluate, at offset s of a window centred at 0,
// the quadratic least-squares fit of the window's 2h + 1 samples.
Eigen::MatrixXd savitzky_golay_weights(int window) {
  const int h = window / 2;
  Eigen::MatrixXd a(window, 3);
  for (int i = 0; i < window; ++i) {
    const double t = i - h;
    a(i, 0) = 1.0;
    a(i, 1) = t;
    a(i, 2) = t * t;
  }
  const Eigen::MatrixXd pinv = (a.transpose() * a).ldlt().solve(a.transpose());  // 3 x window
  Eigen::MatrixXd weights(window, window);
  for (int s = -h; s <= h; ++s) {
    Eigen::RowVector3d basis(1.0, s, static_cast<double>(s) * s);
    weights.row(s + h) = basis * pinv;
  }
  return weights;
}

}  // namespace

void smooth_trajectory(JointTrajectory& trajectory, int window) {
  const int n = trajectory.num_frames();
  if (!smooth_trajectory_rewrites(window, n)) return;
  if (window % 2 == 0) throw Error(fmt::format("smoothing window must be odd, got {}", window));
  const int h = window / 2;
  const Eigen::MatrixXd weights = savitzky_golay_weights(window);
  const int jn = trajectory.num_joints();
  std::vector<Eigen::Quaterniond> q(static_cast<std::size_t>(n));
  std::vector<Eigen::Vector3d> t(static_cast<std::size_t>(n));
  for (int j = 0; j < jn; ++j) {
    for (int f = 0; f < n; ++f) {
      q[f] = trajectory.rotation_quaternion(f, j);
      t[f] = trajectory.translation(f, j);
    }
    for (int f = 0; f < n; ++f) {
      const int centre = std::clamp(f, h, n - 1 - h);
      const int s = f - centre;
      Eigen::Vector4d acc = Eigen::Vector4d::Zero();
      Eigen::Vector3d tacc = Eigen::Vector3d::Zero();
      for (int i = 0; i < window; ++i) {
        const int g = centre - h + i;
        const double w = weights(s + h, i);
        const double sign = q[g].coeffs().dot(q[f].coeffs()) < 0.0 ? -1.0 : 1.0;  // same hemisphere as frame f
        acc += w * sign * q[g].coeffs();
        tacc += w * t[g];
      }
      const double norm = acc.norm();
      if (norm > 1e-9) {
        trajectory.set(f, j, Eigen::Quaterniond(acc / norm), tacc);
      } else {  // a vanishing filtered quaternion (never seen) keeps the frame's own rotation
        RigidTransform g = trajectory.at(f, j);
        g.translation = tacc;
        trajectory.set(f, j, g);
      }
    }
  }
}

void smooth_motion(Motion& motion, const std::vector<std::uint8_t>& is_angle, int window) {
  if (window <= 1 || motion.num_frames < window) return;
  if (window % 2 == 0) throw Error(fmt::format("smoothing window must be odd, got {}", window));
  if (is_angle.size() != static_cast<std::size_t>(motion.num_channels)) {
    throw Error("smooth_motion: is_angle must have one entry per channel");
  }
  const int n = motion.num_frames;
  const int h = window / 2;
  const Eigen::MatrixXd weights = savitzky_golay_weights(window);
  std::vector<double> x(static_cast<std::size_t>(n)), y(static_cast<std::size_t>(n));
  for (int c = 0; c < motion.num_channels; ++c) {
    for (int f = 0; f < n; ++f) x[f] = motion.at(f, c);
    if (is_angle[c]) {
      for (int f = 1; f < n; ++f) {
        const double d = x[f] - x[f - 1];
        x[f] -= 2.0 * std::numbers::pi * std::round(d / (2.0 * std::numbers::pi));
      }
    }
    for (int f = 0; f < n; ++f) {
      const int centre = std::clamp(f, h, n - 1 - h);
      const int s = f - centre;
      double acc = 0.0;
      for (int i = 0; i < window; ++i) acc += weights(s + h, i) * x[centre - h + i];
      y[f] = acc;
    }
    for (int f = 0; f < n; ++f) {
      double v = y[f];
      if (is_angle[c]) {
        // Back near the original value's branch, so that limits and wrapped readers see the same angle.
        const double orig = motion.at(f, c);
        v -= 2.0 * std::numbers::pi * std::round((v - orig) / (2.0 * std::numbers::pi));
      }
      motion.at(f, c) = v;
    }
  }
}

long partly_observed_prior(const Subject& subject, const std::vector<std::uint8_t>& used, int max_markers,
                           Motion& motion, int trunk_min_markers) {
  const Skeleton& skeleton = subject.skeleton;
  const int n = motion.num_frames;
  const int j = skeleton.num_joints();
  const int m = subject.layout.num_markers();
  if (motion.num_channels != skeleton.num_channels() || used.size() != static_cast<std::size_t>(n) * m) {
    throw Error("partly_observed_prior: motion or marker mask does not fit the subject");
  }
  // Markers on each joint or below it (a marker blended over joints counts for each).
  std::vector<std::vector<int>> below(static_cast<std::size_t>(j));
  for (int k = 0; k < m; ++k) {
    std::vector<std::uint8_t> on(static_cast<std::size_t>(j), 0);
    for (const auto& a : subject.layout.markers[static_cast<std::size_t>(k)].attachments) on[a.joint] = 1;
    for (int i = j - 1; i > 0; --i)
      if (on[i]) on[skeleton.joint(i).parent] = 1;
    for (int i = 0; i < j; ++i)
      if (on[i]) below[i].push_back(k);
  }
  // Markers riding mostly on each joint.
  std::vector<std::vector<int>> own(static_cast<std::size_t>(j));
  const std::vector<int> main_joint = subject.layout.main_joints();
  for (int k = 0; k < m; ++k)
    if (main_joint[k] >= 0) own[static_cast<std::size_t>(main_joint[k])].push_back(k);
  // Markers never used at all in the take do not count against a frame.
  auto present_of = [&](const std::vector<int>& ks) {
    std::vector<int> present;
    for (int k : ks) {
      for (int f = 0; f < n; ++f)
        if (used[static_cast<std::size_t>(f) * m + k]) {
          present.push_back(k);
          break;
        }
    }
    return present;
  };
  long count = 0;
  std::vector<std::uint8_t> full(static_cast<std::size_t>(n));
  for (int i = 0; i < j; ++i) {
    const Joint& joint = skeleton.joint(i);
    const auto& ks = below[i];
    if (ks.empty() || joint.num_channels() == 0) continue;
    const bool limb = i > 0 && static_cast<int>(ks.size()) <= max_markers;
    if (!limb && trunk_min_markers <= 0) continue;
    // A limb joint needs all of its markers and those below it; a trunk joint (the root, the spine)
    // trunk_min_markers of its own, enough to fix it whatever the rest of the body does.
    const std::vector<int> present = present_of(limb ? ks : own[static_cast<std::size_t>(i)]);
    if (present.empty()) continue;
    const int need = limb ? static_cast<int>(present.size())
                          : std::min(trunk_min_markers, static_cast<int>(present.size()));
    for (int f = 0; f < n; ++f) {
      int seen = 0;
      for (int k : present) seen += used[static_cast<std::size_t>(f) * m + k] != 0;
      full[f] = seen >= need;
    }
    for (int f = 0; f < n;) {
      if (full[f]) {
        ++f;
        continue;
      }
      int e = f;
      while (e + 1 < n && !full[e + 1]) ++e;
      const int b0 = f - 1, b1 = e + 1;
      if (b0 >= 0 || b1 < n) {
        for (int ci = 0; ci < joint.num_channels(); ++ci) {
          const bool translation = is_translation(joint.channels[ci]);
          if (translation && joint.parent >= 0) continue;
          const int c = joint.first_channel + ci;
          const double v0 = motion.at(b0 >= 0 ? b0 : b1, c);
          double v1 = motion.at(b1 < n ? b1 : b0, c);
          if (!translation) v1 -= 2.0 * std::numbers::pi * std::round((v1 - v0) / (2.0 * std::numbers::pi));
          for (int g = f; g <= e; ++g) {
            const double u = (b0 >= 0 && b1 < n) ? static_cast<double>(g - b0) / (b1 - b0) : 0.0;
            motion.at(g, c) = (1 - u) * v0 + u * v1;
          }
        }
        count += e - f + 1;
      }
      f = e + 1;
    }
  }
  return count;
}

namespace {

// interpolate_unobserved_joints in two steps, so that a trajectory being built frame by frame can take
// it: the runs of unobserved frames of every joint with their borders' local transforms (read before any
// frame is changed), then each frame's globals rebuilt from them. Per run, not per (frame, joint): a
// long take holds no second trajectory of locals.
class UnobservedRuns {
 public:
  // raw_frame(f, out): frame f's globals as they are before any change.
  template <class RawFrame>
  UnobservedRuns(const Subject& subject, const std::vector<std::uint8_t>& used, int n, RawFrame&& raw_frame)
      : skeleton_(subject.skeleton), n_(n), j_(subject.skeleton.num_joints()) {
    const int m = subject.layout.num_markers();
    const int j = j_;
    if (used.size() != static_cast<std::size_t>(n) * m)
      throw Error("interpolate_unobserved_joints: trajectory or marker mask does not fit the subject");
    // seen[f * j + i]: some used marker rides on joint i or below it at frame f.
    std::vector<std::uint8_t> seen(static_cast<std::size_t>(n) * j, 0);
    for (int f = 0; f < n; ++f) {
      std::uint8_t* row = seen.data() + static_cast<std::size_t>(f) * j;
      for (int k = 0; k < m; ++k) {
        if (!used[static_cast<std::size_t>(f) * m + k]) continue;
        for (const auto& a : subject.layout.markers[static_cast<std::size_t>(k)].attachments) row[a.joint] = 1;
      }
      for (int i = j - 1; i > 0; --i)  // parents come before children: fold each subtree into its parent
        if (row[i]) row[skeleton_.joint(i).parent] = 1;
    }
    std::vector<RigidTransform> g(static_cast<std::size_t>(j));
    auto local = [&](int f, int i) {
      raw_frame(f, g.data());
      return local_of(g.data(), i);
    };
    runs_.resize(static_cast<std::size_t>(j));
    for (int i = 0; i < j; ++i) {
      for (int f = 0; f < n;) {
        if (seen[static_cast<std::size_t>(f) * j + i]) {
          ++f;
          continue;
        }
        int e = f;
        while (e + 1 < n && !seen[static_cast<std::size_t>(e + 1) * j + i]) ++e;
        const int b0 = f - 1, b1 = e + 1;
        if (b0 >= 0 || b1 < n) {
          const RigidTransform l0 = local(b0 >= 0 ? b0 : b1, i), l1 = local(b1 < n ? b1 : b0, i);
          runs_[i].push_back({f, e, b0, b1, Eigen::Quaterniond(l0.rotation), Eigen::Quaterniond(l1.rotation),
                              l0.translation, l1.translation});
          count_ += e - f + 1;
        }
        f = e + 1;
      }
    }
    next_.assign(static_cast<std::size_t>(j), 0);
    l_.resize(static_cast<std::size_t>(j));
    row_.resize(static_cast<std::size_t>(j));
  }

  // (frame, joint) pairs the runs change.
  long count() const { return count_; }

  // Frame f's globals `g` (as raw_frame gave them) with the joints unobserved there interpolated; false
  // (g untouched) where no joint is. Frames in increasing order.
  bool apply(int f, RigidTransform* g) {
    bool any = false;
    for (int i = 0; i < j_; ++i) {
      const std::vector<Run>& ri = runs_[i];
      while (next_[i] < ri.size() && ri[next_[i]].last < f) ++next_[i];
      row_[i] = next_[i] < ri.size() && ri[next_[i]].first <= f;
      any = any || row_[i];
    }
    if (!any) return false;
    for (int i = 0; i < j_; ++i) {
      if (!row_[i]) {
        l_[i] = local_of(g, i);
        continue;
      }
      const Run& r = runs_[i][next_[i]];
      const double u = (r.b0 >= 0 && r.b1 < n_) ? static_cast<double>(f - r.b0) / (r.b1 - r.b0) : 0.0;
      l_[i].rotation = r.q0.slerp(u, r.q1).normalized().toRotationMatrix();
      l_[i].translation = (1 - u) * r.t0 + u * r.t1;
    }
    for (int i = 0; i < j_; ++i) {
      const int p = skeleton_.joint(i).parent;
      g[i] = p < 0 ? l_[i] : g[p].compose(l_[i]);
    }
    return true;
  }

 private:
  struct Run {
    int first, last, b0, b1;
    Eigen::Quaterniond q0, q1;
    Eigen::Vector3d t0, t1;
  };
  RigidTransform local_of(const RigidTransform* g, int i) const {
    const int p = skeleton_.joint(i).parent;
    return p < 0 ? g[i] : g[p].inverse().compose(g[i]);
  }

  const Skeleton& skeleton_;
  int n_, j_;
  long count_ = 0;
  std::vector<std::vector<Run>> runs_;
  std::vector<std::size_t> next_;  // per joint, its first run not yet past
  std::vector<RigidTransform> l_;
  std::vector<std::uint8_t> row_;
};

}  // namespace

long interpolate_unobserved_joints(const Subject& subject, const std::vector<std::uint8_t>& used,
                                   JointTrajectory& trajectory) {
  const int n = trajectory.num_frames();
  const int j = trajectory.num_joints();
  if (j != subject.skeleton.num_joints())
    throw Error("interpolate_unobserved_joints: trajectory or marker mask does not fit the subject");
  UnobservedRuns runs(subject, used, n, [&](int f, RigidTransform* out) { trajectory.get_frame(f, out); });
  std::vector<RigidTransform> g(static_cast<std::size_t>(j));
  for (int f = 0; f < n; ++f) {
    trajectory.get_frame(f, g.data());
    if (!runs.apply(f, g.data())) continue;
    for (int i = 0; i < j; ++i) trajectory.set(f, i, g[static_cast<std::size_t>(i)]);
  }
  return runs.count();
}

JointTrajectory reference_trajectory(const Subject& subject, const Motion& motion,
                                     const std::vector<std::uint8_t>* unobserved_from, int smoothing_window) {
  const Skeleton& skeleton = subject.skeleton;
  const int n = motion.num_frames, j = skeleton.num_joints();
  if (motion.num_channels != skeleton.num_channels())
    throw Error(fmt::format("reference_trajectory: the motion has {} channels, the skeleton {}", motion.num_channels,
                            skeleton.num_channels()));
  // FK frame by frame, the unobserved joints interpolated in each frame's whole row, then the row stored
  // (compact when the smoother rewrites every rotation next): no whole trajectory is held at any time.
  std::optional<UnobservedRuns> runs;
  if (unobserved_from != nullptr)
    runs.emplace(subject, *unobserved_from, n,
                 [&](int f, RigidTransform* out) { forward_kinematics(skeleton, motion.frame(f), out); });
  const bool compact = smooth_trajectory_rewrites(smoothing_window, n);
  JointTrajectory t(n, j, compact);
  std::vector<RigidTransform> g(static_cast<std::size_t>(j));
  for (int f = 0; f < n; ++f) {
    forward_kinematics(skeleton, motion.frame(f), g.data());
    if (runs) runs->apply(f, g.data());
    for (int i = 0; i < j; ++i) {
      const RigidTransform& gi = g[static_cast<std::size_t>(i)];
      if (compact)
        t.set(f, i, Eigen::Quaterniond(gi.rotation), gi.translation);
      else
        t.set(f, i, gi);
    }
  }
  smooth_trajectory(t, smoothing_window);
  return t;
}

LayoutMarkers remove_take_outliers(const Subject& subject, const MarkerTake& take, const MarkerMatch& match,
                                   const Motion* ordinary, const OutlierOptions& options, int num_threads,
                                   std::vector<std::uint8_t>* rejected, const char* who) {
  const int n = take.num_frames();
  const int m = subject.layout.num_markers();
  if (match.take_column.size() != static_cast<std::size_t>(m)) {
    throw Error(fmt::format("{}: the marker match does not fit the subject's layout", who));
  }
  Motion own_ordinary;
  if (ordinary == nullptr) {
    SolveOptions plain;
    plain.num_threads = num_threads;
    plain.allow_missing_markers = true;
    own_ordinary = std::move(solve_take(subject, take, plain).motion);
    ordinary = &own_ordinary;
  }
  if (ordinary->num_frames != n || ordinary->num_channels != subject.skeleton.num_channels()) {
    throw Error(fmt::format("{}: the ordinary solve does not match the take's frames or the skeleton", who));
  }
  const MarkerDistanceRanges ranges = MarkerDistanceRanges::from_motion(subject, *ordinary);

  LayoutMarkers out;
  out.observed.assign(static_cast<std::size_t>(n) * m, Eigen::Vector3d::Zero());
  out.valid.assign(static_cast<std::size_t>(n) * m, 0);
  for (int f = 0; f < n; ++f) {
    for (int k = 0; k < m; ++k) {
      const int col = match.take_column[k];
      if (col < 0 || !take.valid(f, col)) continue;
      out.observed[static_cast<std::size_t>(f) * m + k] = take.position(f, col);
      out.valid[static_cast<std::size_t>(f) * m + k] = 1;
    }
  }
  const std::vector<std::uint8_t> valid_before = out.valid;
  const std::vector<std::uint8_t> suspects = jump_suspects(subject, out.observed, out.valid, n, take.rate, options);
  remove_outlier_markers(ranges, out.observed, out.valid, n, options, num_threads, &suspects);
  if (rejected != nullptr) {
    rejected->assign(out.valid.size(), 0);
    for (std::size_t i = 0; i < out.valid.size(); ++i) (*rejected)[i] = valid_before[i] && !out.valid[i];
  }
  return out;
}

ReferenceSolve KinematicReference::resolve(const Subject&, const MarkerTake&, Motion, double,
                                           const RunContext&) const {
  throw Error("the reference \"" + name() + "\" cannot be solved again from its own poses (can_resolve() is false)");
}

ReferenceSolve RobustSolveReference::solve(const Subject& subject, const MarkerTake& take, const MarkerMatch& match,
                                           const Motion* ordinary, const RunContext& run) const {
  const int n = take.num_frames();
  const int m = subject.layout.num_markers();
  const int num_threads = run.num_threads;
  ReferenceSolve result;
  std::vector<std::uint8_t> rejected;
  LayoutMarkers markers =
      remove_take_outliers(subject, take, match, ordinary, options_.outliers, num_threads, &rejected, "robust reference");
  result.rejected = FrameGrid<std::uint8_t>(n, m, std::move(rejected));
  // The cleaned take in layout order (so the solve's match is the identity).
  MarkerTake cleaned(n, m, std::move(markers.observed), std::move(markers.valid));
  cleaned.rate = take.rate;
  for (int k = 0; k < m; ++k) cleaned.labels[k] = subject.layout.markers[static_cast<std::size_t>(k)].label;

  SolveOptions so = options_.solve;
  so.num_threads = num_threads;
  so.progress = run.progress;
  SolveResult robust = solve_take(subject, cleaned, so);
  if (options_.prior_weight > 0.0) {
    Motion prior = robust.motion;
    if (partly_observed_prior(subject, cleaned.valid_mask(), options_.prior_max_markers, prior,
                              options_.prior_trunk_min_markers) > 0) {
      // Only the frames whose prior differs are solved again: each frame is solved on its own from its
      // prior pose, so they go into a take of their own and back.
      const int nc = prior.num_channels;
      std::vector<int> frames;
      for (int f = 0; f < n; ++f)
        if (!std::equal(prior.frame(f), prior.frame(f) + nc, robust.motion.frame(f))) frames.push_back(f);
      const int nf = static_cast<int>(frames.size());
      Motion start(nf, nc, prior.frame_time);
      for (int i = 0; i < nf; ++i)
        std::copy(prior.frame(frames[static_cast<std::size_t>(i)]), prior.frame(frames[static_cast<std::size_t>(i)]) + nc,
                  start.frame(i));
      prior = Motion();  // its poses of these frames are in `start`
      std::vector<HiddenFill> hidden;
      if (options_.hidden_fill_max_s > 0 && options_.hidden_fill_min_own_markers > 0)
        hidden = fill_hidden_markers(subject, cleaned, frames, options_.hidden_fill_min_own_markers, options_);
      // `part`, the rows of these frames, made in the cleaned positions' own storage (row i comes from
      // row frames[i] >= i, so moving the rows down in order reads each before it is overwritten): the
      // cleaned take is not held beside it. Storage freed of the rows left out once they are most of it.
      std::vector<Eigen::Vector3d> positions = std::move(cleaned.positions());
      std::vector<std::uint8_t> valid(static_cast<std::size_t>(nf) * m, 0);
      for (int i = 0; i < nf; ++i) {
        const int f = frames[static_cast<std::size_t>(i)];
        for (int k = 0; k < m; ++k) {
          const std::size_t to = static_cast<std::size_t>(i) * m + k, from = static_cast<std::size_t>(f) * m + k;
          valid[to] = cleaned.valid(f, k);
          positions[to] = valid[to] ? positions[from] : Eigen::Vector3d::Zero();
        }
      }
      positions.resize(static_cast<std::size_t>(nf) * m);
      if (nf < n / 2) positions.shrink_to_fit();
      MarkerTake part(nf, m, std::move(positions), std::move(valid));
      part.rate = cleaned.rate;
      part.labels = cleaned.labels;
      for (const HiddenFill& h : hidden) part.set(h.row, h.marker, h.position);
      SolveOptions po = so;
      po.smoothness_weight = options_.prior_weight;
      const SolveResult again = solve_take(subject, part, po, std::move(start));
      for (int i = 0; i < nf; ++i)  // a frame bridged there has other neighbours than here: keep the first
        if (!(again.flags[static_cast<std::size_t>(i)] & kFrameBridged))
          std::copy(again.motion.frame(i), again.motion.frame(i) + nc, robust.motion.frame(frames[static_cast<std::size_t>(i)]));
    }
  }
  // Only the cleaned take's validity is read from here on: its positions (24 B per layout marker and
  // frame) are not held beside the trajectory.
  std::vector<Eigen::Vector3d>().swap(cleaned.positions());
  result.globals = reference_trajectory(subject, robust.motion,
                                        options_.interpolate_unobserved ? &cleaned.valid_mask() : nullptr,
                                        options_.smoothing_window);
  result.channels = std::move(robust.motion);
  return result;
}

ReferenceSolve RobustSolveReference::resolve(const Subject& subject, const MarkerTake& markers, Motion start,
                                             double tolerance, const RunContext& run) const {
  SolveOptions so = options_.solve;
  so.num_threads = run.num_threads;
  so.progress = run.progress;
  so.step_tolerance = std::max(so.step_tolerance, tolerance);
  so.cost_tolerance = std::max(so.cost_tolerance, tolerance);
  SolveResult again = solve_take(subject, markers, so, std::move(start));
  ReferenceSolve result;
  result.globals = reference_trajectory(subject, again.motion, nullptr, options_.smoothing_window);
  result.channels = std::move(again.motion);
  return result;
}

ReferenceTraits RobustSolveReference::traits() const {
  return {options_.smoothing_window, std::max(1, options_.prior_trunk_min_markers)};
}

std::vector<Setting> RobustSolveReference::settings() const {
  const RobustSolveOptions& r = options_;
  return {{"outlier_margin_fraction", r.outliers.margin_fraction},
          {"outlier_margin_m", r.outliers.margin_m},
          {"jump_m", r.outliers.jump_m},
          {"jump_max_s", r.outliers.jump_max_s},
          {"loss_scale_m", r.solve.loss_scale},
          {"smoothness_weight", r.solve.smoothness_weight},
          {"prior_weight", r.prior_weight},
          {"prior_max_markers", r.prior_max_markers},
          {"prior_trunk_min_markers", r.prior_trunk_min_markers},
          {"hidden_fill_max_s", r.hidden_fill_max_s},
          {"hidden_fill_pca_max_s", r.hidden_fill_pca_max_s},
          {"hidden_fill_min_own_markers", r.hidden_fill_min_own_markers},
          {"hidden_fill_max_error_m", r.hidden_fill_max_error_m},
          {"hidden_fill_pca", r.hidden_fill_pca},
          {"hidden_fill_pca_window_lengths", r.hidden_fill_pca_window_lengths},
          {"hidden_fill_pca_window_frames", r.hidden_fill_pca_window_frames},
          {"hidden_fill_spline_good_m", r.hidden_fill_spline_good_m},
          {"interpolate_unobserved", r.interpolate_unobserved},
          {"smoothing_window", r.smoothing_window}};
}

}  // namespace kinrepair
