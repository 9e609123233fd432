#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <Eigen/Geometry>

#include "kinrepair/core/error.h"
#include "kinrepair/skeleton/euler.h"
#include "solve/workspace_impl.h"

namespace kinrepair {

void SolveOptions::validate() const {
  auto bad = [](const std::string& what) { throw Error("solve options: " + what); };
  if (max_iterations < 1) bad(fmt::format("max_iterations must be >= 1, got {}", max_iterations));
  if (cold_max_iterations < 1) bad(fmt::format("cold_max_iterations must be >= 1, got {}", cold_max_iterations));
  if (!(step_tolerance >= 0.0) || !std::isfinite(step_tolerance))
    bad(fmt::format("step_tolerance must be finite and >= 0, got {}", step_tolerance));
  if (!(cost_tolerance >= 0.0) || !std::isfinite(cost_tolerance))
    bad(fmt::format("cost_tolerance must be finite and >= 0, got {}", cost_tolerance));
  if (!(initial_lambda > 0.0) || !std::isfinite(initial_lambda))
    bad(fmt::format("initial_lambda must be finite and > 0, got {}", initial_lambda));
  if (min_valid_markers < 1) bad(fmt::format("min_valid_markers must be >= 1, got {}", min_valid_markers));
  for (std::size_t m = 0; m < marker_weights.size(); ++m)
    if (!(marker_weights[m] >= 0.0) || !std::isfinite(marker_weights[m]))
      bad(fmt::format("marker_weights[{}] must be finite and >= 0, got {}", m, marker_weights[m]));
  if (loss != RobustLoss::kNone && (!(loss_scale > 0.0) || !std::isfinite(loss_scale)))
    bad(fmt::format("loss_scale must be finite and > 0, got {}", loss_scale));
  if (!(smoothness_weight >= 0.0) || !std::isfinite(smoothness_weight))
    bad(fmt::format("smoothness_weight must be finite and >= 0, got {}", smoothness_weight));
  if (chunk_frames < 1) bad(fmt::format("chunk_frames must be >= 1, got {}", chunk_frames));
  if (!(handover_ratio > 0.0 && handover_ratio <= 1.0))
    bad(fmt::format("handover_ratio must be in (0, 1], got {}", handover_ratio));
  if (cold_start_candidates < 1)
    bad(fmt::format("cold_start_candidates must be >= 1, got {}", cold_start_candidates));
  if (warmup_frames < 0) bad(fmt::format("warmup_frames must be >= 0, got {}", warmup_frames));
  if (num_threads < 0) bad(fmt::format("num_threads must be >= 0, got {}", num_threads));
}

std::string SolveSummary::to_string() const {
  const double fps = seconds > 0.0 ? frames / seconds : 0.0;
  return fmt::format("{} frames, marker RMS {:.2f} mm (max frame {:.2f} mm), {:.2f} iterations/frame, {} bridged, "
                     "{} not converged, {} chunks handed over, {:.3f} s ({:.0f} frames/s, {} threads)",
                     frames, marker_rms * 1e3, max_frame_rms * 1e3, mean_iterations, bridged_frames,
                     unconverged_frames, handovers, seconds, fps, threads);
}

namespace {

// Observed positions and validity of one take frame, per layout marker.
void gather(const MarkerTake& take, const std::vector<int>& column, int f, std::vector<Eigen::Vector3d>& obs,
            std::vector<std::uint8_t>& valid) {
  for (std::size_t m = 0; m < column.size(); ++m) {
    const int c = column[m];
    valid[m] = c >= 0 && take.valid(f, c) ? 1 : 0;
    if (valid[m]) obs[m] = take.position(f, c);
  }
}

// The robust cold start of a chunk (SolveOptions::cold_start_candidates, cold_start_hierarchical): for
// each root placement (initial_pose() turned about the lab vertical) a plain whole-body solve and a
// hierarchical one (stages outward from the root, then the whole body); the lowest cost is kept, the
// first on ties. The root and the stages come from the model (SolveModel::Impl); this holds the stage
// options and workspaces of one thread, built once per thread (allocation only); solve() allocates nothing.
class ColdStart {
 public:
  ColdStart(const SolveModel& model, const SolveOptions& options) : s_(model.subject()), o_(options) {
    const SolveModel::Impl& m = model.impl();
    root_ok_ = m.root_ok;
    order_ = m.root_order;
    std::copy_n(m.root_rot, 3, rot_);
    std::copy_n(m.root_tr, 3, tr_);
    // Stage d (SolveModel::Impl::cold_start_stages) fits the markers attached only to joints at most d
    // channelled joints below the root, with the caller's weights; stages left with fewer than 3 weighted
    // markers are skipped.
    if (root_ok_ && options.cold_start_hierarchical) {
      for (const ColdStartStage& stage : m.cold_start_stages()) {
        Stage st;
        st.options = options;
        st.options.smoothness_weight = 0.0;
        st.options.frozen_channels = stage.frozen;
        st.options.marker_weights.assign(static_cast<std::size_t>(m.nm), 0.0);
        int markers = 0;
        for (int i = 0; i < m.nm; ++i) {
          const std::size_t mu = static_cast<std::size_t>(i);
          const double wm = options.marker_weights.empty() ? 1.0 : options.marker_weights[mu];
          st.options.marker_weights[mu] = stage.markers[mu] ? wm : 0.0;
          markers += st.options.marker_weights[mu] > 0.0 ? 1 : 0;
        }
        if (markers < 3) continue;
        st.ws = std::make_unique<SolveWorkspace>(stage.model);
        stages_.push_back(std::move(st));
      }
    }
    const std::size_t nc = static_cast<std::size_t>(m.nc);
    base_.assign(nc, 0.0);
    cand_.assign(nc, 0.0);
    best_.assign(nc, 0.0);
  }

  // Cold solve of one frame into q (num_channels values).
  FrameSolve solve(std::span<const Eigen::Vector3d> obs, std::span<const std::uint8_t> valid, std::span<double> q,
                   SolveWorkspace& ws) {
    initial_pose(s_, obs, valid, base_, ws);
    const int candidates = root_ok_ ? o_.cold_start_candidates : 1;
    if (candidates <= 1 && stages_.empty()) return solve_frame_impl(ws.impl(), obs, valid, base_, q, o_, o_.cold_max_iterations, false);
    // The base placement's root transform and the centroid of the valid markers (skeleton space).
    ws.impl().cur.q = base_;
    ws.impl().evaluate(ws.impl().cur);
    const RigidTransform g0 = ws.impl().cur.globals[0];
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    int count = 0;
    for (std::size_t m = 0; m < valid.size(); ++m) {
      if (!valid[m] || !obs[m].allFinite()) continue;
      centre += s_.lab.to_skeleton(obs[m]);
      ++count;
    }
    centre /= std::max(count, 1);
    // The lab vertical (Z) in skeleton space.
    const Eigen::Vector3d up = s_.lab.rotation.transpose() * Eigen::Vector3d::UnitZ();
    FrameSolve best;
    bool have = false;
    for (int k = 0; k < candidates; ++k) {
      // Candidate k: the base placement turned by k / candidates of a turn about the vertical.
      const double yaw = 2.0 * 3.14159265358979323846 * k / candidates;
      const Eigen::Matrix3d turn = Eigen::AngleAxisd(yaw, up).toRotationMatrix();
      for (int pass = 0; pass < (stages_.empty() ? 1 : 2); ++pass) {
        std::copy(base_.begin(), base_.end(), cand_.begin());
        if (k > 0) set_root(turn * g0.rotation, turn * (g0.translation - centre) + centre, cand_);
        if (pass == 1) {
          for (Stage& st : stages_) {
            int seen = 0;
            for (std::size_t m = 0; m < valid.size(); ++m)
              seen += valid[m] && st.options.marker_weights[m] > 0.0 && obs[m].allFinite() ? 1 : 0;
            if (seen >= std::max(3, o_.min_valid_markers))
              solve_frame_impl(st.ws->impl(), obs, valid, cand_, cand_, st.options, o_.cold_max_iterations, false);
          }
        }
        const FrameSolve fs = solve_frame_impl(ws.impl(), obs, valid, cand_, cand_, o_, o_.cold_max_iterations, false);
        // A later candidate must be clearly better (1 %): near-ties keep the plain solve.
        if (!have || fs.cost < kBetter * best.cost) {
          best = fs;
          std::copy(cand_.begin(), cand_.end(), best_.begin());
          // The root angles as the Euler triple nearest the standard placement (a turned start may end in
          // an equivalent triple).
          if (have) {
            const Eigen::Vector3d a(best_[static_cast<std::size_t>(rot_[0])], best_[static_cast<std::size_t>(rot_[1])],
                                    best_[static_cast<std::size_t>(rot_[2])]);
            const Eigen::Vector3d near(base_[static_cast<std::size_t>(rot_[0])], base_[static_cast<std::size_t>(rot_[1])],
                                       base_[static_cast<std::size_t>(rot_[2])]);
            const Eigen::Vector3d b = matrix_to_euler(euler_to_matrix(order_, a), order_, &near);
            for (int i = 0; i < 3; ++i) best_[static_cast<std::size_t>(rot_[i])] = b[i];
          }
          have = true;
        }
      }
    }
    std::copy(best_.begin(), best_.end(), q.begin());
    return best;
  }

 private:
  static constexpr double kBetter = 0.99;
  struct Stage {
    SolveOptions options;
    std::unique_ptr<SolveWorkspace> ws;
  };

  // Sets q's root channels so that the root's global transform is (rotation, translation).
  void set_root(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation, std::span<double> q) const {
    const Joint& root = s_.skeleton.joint(0);
    const Eigen::Matrix3d e = root.pre_rotation.transpose() * rotation * root.post_rotation.transpose();
    const Eigen::Vector3d near(q[static_cast<std::size_t>(rot_[0])], q[static_cast<std::size_t>(rot_[1])],
                               q[static_cast<std::size_t>(rot_[2])]);
    const Eigen::Vector3d angles = matrix_to_euler(e, order_, &near);
    for (int i = 0; i < 3; ++i) q[static_cast<std::size_t>(rot_[i])] = angles[i];
    for (int i = 0; i < 3; ++i) {
      const int ax = dof_axis(s_.skeleton.channel_dof(tr_[i]));
      q[static_cast<std::size_t>(tr_[i])] = translation[ax] - root.offset[ax];
    }
  }

  const Subject& s_;
  const SolveOptions& o_;
  std::vector<Stage> stages_;
  bool root_ok_ = false;
  EulerOrder order_{};
  int rot_[3] = {-1, -1, -1}, tr_[3] = {-1, -1, -1};
  std::vector<double> base_, cand_, best_;
};

// Everything solve_take needs after the checks, on a model that fits the options.
SolveResult solve_take_impl(const SolveModel& model, const MarkerTake& take, const SolveOptions& options,
                            const Motion* initial, std::chrono::steady_clock::time_point t0,
                            Motion* in_place = nullptr);

}  // namespace

SolveResult solve_take(const Subject& subject, const MarkerTake& take, const SolveOptions& options) {
  return solve_take(subject, take, options, nullptr);
}

SolveResult solve_take(const Subject& subject, const MarkerTake& take, const SolveOptions& options,
                       const Motion* initial) {
  const auto t0 = std::chrono::steady_clock::now();
  options.validate();
  // Validates the subject and the frozen channels (before the threads start).
  const SolveModel model(subject, options);
  return solve_take_impl(model, take, options, initial, t0);
}

SolveResult solve_take(const Subject& subject, const MarkerTake& take, const SolveOptions& options,
                       Motion&& initial) {
  const auto t0 = std::chrono::steady_clock::now();
  options.validate();
  const SolveModel model(subject, options);
  return solve_take_impl(model, take, options, &initial, t0, &initial);
}

SolveResult solve_take(const SolveModel& model, const MarkerTake& take, const SolveOptions& options,
                       const Motion* initial) {
  const auto t0 = std::chrono::steady_clock::now();
  options.validate();
  // The subject may have been changed since the model was built (offsets, weights: allowed).
  model.subject().validate();
  if (options.frozen_channels != model.frozen_channels())
    throw Error("solve_take: the model was built with other frozen channels than the options'");
  return solve_take_impl(model, take, options, initial, t0);
}

namespace {

SolveResult solve_take_impl(const SolveModel& model, const MarkerTake& take, const SolveOptions& options,
                            const Motion* initial, std::chrono::steady_clock::time_point t0, Motion* in_place) {
  const Subject& subject = model.subject();
  const int nm = subject.layout.num_markers(), nc = subject.skeleton.num_channels();
  if (!options.marker_weights.empty() && options.marker_weights.size() != static_cast<std::size_t>(nm))
    throw Error(fmt::format("solve options: {} marker weights for {} layout markers", options.marker_weights.size(), nm));
  SolveResult result;
  MatchOptions match_options;
  match_options.allow_missing = options.allow_missing_markers;
  result.match = match_markers(subject.layout, take, match_options);
  const int n = take.num_frames();
  if (initial != nullptr && (initial->num_frames != n || initial->num_channels != nc)) {
    throw Error(fmt::format("solve_take: the initial motion has {} frames x {} channels, the take and skeleton need "
                            "{} x {}",
                            initial->num_frames, initial->num_channels, n, nc));
  }
  if (in_place != nullptr) {  // `initial` is *in_place: each frame's start is read from the frame itself
    result.motion = std::move(*in_place);
    result.motion.frame_time = take.rate > 0.0 ? 1.0 / take.rate : 0.0;
    initial = &result.motion;
  } else {
    result.motion = Motion(n, nc, take.rate > 0.0 ? 1.0 / take.rate : 0.0);
  }
  result.rms.assign(static_cast<std::size_t>(n), 0.0);
  result.iterations.assign(static_cast<std::size_t>(n), 0);
  result.flags.assign(static_cast<std::size_t>(n), 0);
  std::vector<int> valid_count(static_cast<std::size_t>(n), 0);
  // This thread's workspace (chunk handover, bridging, the summary).
  SolveWorkspace probe(model);

  // Per-thread state, built on a thread's first chunk from the shared model and reused for its later
  // chunks: no state carries from one chunk to the next (each begins with a cold start or from
  // `initial`), so the result does not depend on which thread ran which chunk.
  struct Worker {
    SolveWorkspace ws;
    std::optional<ColdStart> cold;  // not with `initial`
    std::vector<Eigen::Vector3d> obs;
    std::vector<std::uint8_t> valid;
    std::vector<double> q;
    Worker(const SolveModel& model, const SolveOptions& options, bool cold_starts, int nm, int nc)
        : ws(model), obs(static_cast<std::size_t>(nm), Eigen::Vector3d::Zero()),
          valid(static_cast<std::size_t>(nm), 0), q(static_cast<std::size_t>(nc), 0.0) {
      if (cold_starts) cold.emplace(model, options);
    }
  };
  tbb::enumerable_thread_specific<std::unique_ptr<Worker>> workers;

  // Fixed chunks: the work of chunk k depends only on k, never on which thread runs it.
  const int chunk = options.chunk_frames;
  const int chunks = (n + chunk - 1) / chunk;
  auto solve_chunk = [&](int k) {
    const int begin = k * chunk, end = std::min(n, begin + chunk);
    const int start = std::max(0, begin - options.warmup_frames);
    std::unique_ptr<Worker>& local = workers.local();
    if (!local) local = std::make_unique<Worker>(model, options, initial == nullptr, nm, nc);
    SolveWorkspace& ws = local->ws;
    std::vector<Eigen::Vector3d>& obs = local->obs;
    std::vector<std::uint8_t>& valid = local->valid;
    std::vector<double>& q = local->q;
    bool warm = false;
    for (int f = start; f < end; ++f) {
      gather(take, result.match.take_column, f, obs, valid);
      FrameSolve fs;
      std::uint8_t flags = 0;
      if (initial != nullptr) {
        // Every frame from the given pose: no cold start, no dependence on the previous frame.
        if (f < begin) continue;
        std::copy_n(initial->frame(f), nc, q.begin());
        fs = solve_frame_impl(ws.impl(), obs, valid, q, q, options, options.max_iterations, true);
      } else if (!warm) {
        // Cold start at the first solvable frame: standard pose, more iterations, no prior.
        int count = 0;
        for (std::uint8_t v : valid) count += v;
        if (count >= options.min_valid_markers) {
          fs = local->cold->solve(obs, valid, q, ws);
          warm = fs.solved;
          flags |= kFrameColdStart;
        } else {
          fs.valid_markers = count;
        }
      } else {
        fs = solve_frame_impl(ws.impl(), obs, valid, q, q, options, options.max_iterations, true);
      }
      if (f < begin) continue;
      const std::size_t fu = static_cast<std::size_t>(f);
      if (!fs.solved) flags = kFrameBridged;
      if (fs.solved && !fs.converged) flags |= kFrameNotConverged;
      result.flags[fu] = flags;
      result.iterations[fu] = fs.iterations;
      result.rms[fu] = fs.rms;
      valid_count[fu] = fs.valid_markers;
      std::copy(q.begin(), q.end(), result.motion.frame(f));
    }
  };
  const int threads = options.num_threads > 0 ? options.num_threads
                                              : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // Progress: frames of the chunks solved so far, one serialised call per chunk.
  std::mutex progress_mutex;
  std::int64_t frames_done = 0;
  auto chunk_done = [&](int k) {
    if (!options.progress) return;
    std::lock_guard lock(progress_mutex);
    frames_done += std::min(n, (k + 1) * chunk) - k * chunk;
    options.progress(frames_done, n);
  };
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, chunks, 1), [&](const tbb::blocked_range<int>& r) {
      for (int k = r.begin(); k != r.end(); ++k) {
        solve_chunk(k);
        chunk_done(k);
      }
    });
  });

  // Chunk handover (SolveOptions::chunk_handover): a chunk whose cold start fell into a wrong minimum is
  // re-solved warm from its neighbour when that fits clearly better. Runs on this thread, in a fixed order.
  if (options.chunk_handover && chunks > 1 && initial == nullptr) {
    std::vector<Eigen::Vector3d> hobs(static_cast<std::size_t>(nm), Eigen::Vector3d::Zero());
    std::vector<std::uint8_t> hvalid(static_cast<std::size_t>(nm), 0);
    std::vector<double> hq(static_cast<std::size_t>(nc), 0.0);
    struct Run {
      std::vector<double> q, rms;
      std::vector<int> iterations, valid;
      std::vector<std::uint8_t> flags;
      double sse = 0.0;
    } run;
    // Frames [begin, end) warm frame to frame from `seed`, forwards (dir > 0) or backwards, into `run`.
    auto warm_run = [&](int begin, int end, int dir, const double* seed) {
      const std::size_t len = static_cast<std::size_t>(end - begin);
      run.q.assign(len * static_cast<std::size_t>(nc), 0.0);
      run.rms.assign(len, 0.0);
      run.iterations.assign(len, 0);
      run.valid.assign(len, 0);
      run.flags.assign(len, 0);
      run.sse = 0.0;
      std::copy(seed, seed + nc, hq.begin());
      for (int i = 0; i < end - begin; ++i) {
        const int f = dir > 0 ? begin + i : end - 1 - i;
        const std::size_t o = static_cast<std::size_t>(f - begin);
        gather(take, result.match.take_column, f, hobs, hvalid);
        const FrameSolve fs = solve_frame_impl(probe.impl(), hobs, hvalid, hq, hq, options, options.max_iterations, true);
        run.flags[o] = !fs.solved ? kFrameBridged : (fs.converged ? 0 : kFrameNotConverged);
        run.rms[o] = fs.rms;
        run.iterations[o] = fs.iterations;
        run.valid[o] = fs.valid_markers;
        if (fs.solved) run.sse += fs.rms * fs.rms * fs.valid_markers;
        std::copy(hq.begin(), hq.end(), run.q.begin() + static_cast<std::ptrdiff_t>(o * static_cast<std::size_t>(nc)));
      }
    };
    auto chunk_sse = [&](int begin, int end) {
      double e = 0.0;
      for (int f = begin; f < end; ++f) {
        const std::size_t fu = static_cast<std::size_t>(f);
        if (!(result.flags[fu] & kFrameBridged)) e += result.rms[fu] * result.rms[fu] * valid_count[fu];
      }
      return e;
    };
    // Chunk [begin, end) from the solved neighbour frame `from`, starting at frame `at` (its first or last).
    auto try_handover = [&](int begin, int end, int from, int at) {
      const std::size_t fu = static_cast<std::size_t>(from), au = static_cast<std::size_t>(at);
      if ((result.flags[fu] & kFrameBridged) || (result.flags[au] & kFrameBridged)) return;
      const double* seed = result.motion.frame(from);
      std::copy(seed, seed + nc, hq.begin());
      gather(take, result.match.take_column, at, hobs, hvalid);
      const FrameSolve fs = solve_frame_impl(probe.impl(), hobs, hvalid, hq, hq, options, options.max_iterations, true);
      const double own = result.rms[au];
      if (!fs.solved || !(fs.rms < options.handover_ratio * own) || !(fs.rms < own - 1e-3)) return;
      warm_run(begin, end, at == begin ? 1 : -1, seed);
      if (!(run.sse < chunk_sse(begin, end))) return;
      for (int f = begin; f < end; ++f) {
        const std::size_t o = static_cast<std::size_t>(f - begin), g = static_cast<std::size_t>(f);
        result.flags[g] = run.flags[o];
        result.rms[g] = run.rms[o];
        result.iterations[g] = run.iterations[o];
        valid_count[g] = run.valid[o];
        std::copy_n(run.q.begin() + static_cast<std::ptrdiff_t>(o * static_cast<std::size_t>(nc)), nc, result.motion.frame(f));
      }
      ++result.summary.handovers;
    };
    for (int k = 1; k < chunks; ++k) try_handover(k * chunk, std::min(n, (k + 1) * chunk), k * chunk - 1, k * chunk);
    for (int k = chunks - 2; k >= 0; --k) {
      const int end = std::min(n, (k + 1) * chunk);
      try_handover(k * chunk, end, end, end - 1);
    }
  }

  // Bridge unsolved frames: per channel, linear between the solved neighbours (held at the ends).
  int prev = -1;
  for (int f = 0; f <= n; ++f) {
    if (f < n && (result.flags[static_cast<std::size_t>(f)] & kFrameBridged)) continue;
    const int a = prev, b = f < n ? f : -1;  // solved frames around the run (prev, f)
    for (int t = prev + 1; t < f; ++t) {
      double* out = result.motion.frame(t);
      if (a < 0 && b < 0) {
        std::vector<Eigen::Vector3d> none(static_cast<std::size_t>(nm), Eigen::Vector3d::Zero());
        std::vector<std::uint8_t> no_valid(static_cast<std::size_t>(nm), 0);
        initial_pose(subject, none, no_valid, std::span<double>(out, static_cast<std::size_t>(nc)), probe);
      } else if (a < 0 || b < 0) {
        const double* src = result.motion.frame(a < 0 ? b : a);
        std::copy(src, src + nc, out);
      } else {
        const double u = static_cast<double>(t - a) / (b - a);
        const double* pa = result.motion.frame(a);
        const double* pb = result.motion.frame(b);
        for (int c = 0; c < nc; ++c) out[c] = (1.0 - u) * pa[c] + u * pb[c];
      }
    }
    prev = f;
  }
  // RMS of the bridged poses against whatever markers those frames have.
  std::vector<Eigen::Vector3d> obs(static_cast<std::size_t>(nm), Eigen::Vector3d::Zero());
  std::vector<std::uint8_t> valid(static_cast<std::size_t>(nm), 0);
  for (int f = 0; f < n; ++f) {
    const std::size_t fu = static_cast<std::size_t>(f);
    if (!(result.flags[fu] & kFrameBridged) || valid_count[fu] == 0) continue;
    gather(take, result.match.take_column, f, obs, valid);
    probe.evaluate(std::span<const double>(result.motion.frame(f), static_cast<std::size_t>(nc)));
    double sum = 0.0;
    for (int m = 0; m < nm; ++m)
      if (valid[static_cast<std::size_t>(m)])
        sum += (probe.markers_lab()[m] - obs[static_cast<std::size_t>(m)]).squaredNorm();
    result.rms[fu] = std::sqrt(sum / valid_count[fu]);
  }

  // Summary.
  SolveSummary& s = result.summary;
  s.frames = n;
  s.threads = threads;
  double sq = 0.0, samples = 0.0, iters = 0.0;
  int solved = 0;
  for (int f = 0; f < n; ++f) {
    const std::size_t fu = static_cast<std::size_t>(f);
    sq += result.rms[fu] * result.rms[fu] * valid_count[fu];
    samples += valid_count[fu];
    s.max_frame_rms = std::max(s.max_frame_rms, result.rms[fu]);
    if (result.flags[fu] & kFrameBridged) {
      ++s.bridged_frames;
    } else {
      ++solved;
      iters += result.iterations[fu];
    }
    if (result.flags[fu] & kFrameNotConverged) ++s.unconverged_frames;
  }
  s.marker_rms = samples > 0 ? std::sqrt(sq / samples) : 0.0;
  // How well the subject fits, whatever broken samples add to the RMS: per frame (at most 1000, evenly
  // spread: one FK each) the lower quartile of the observed markers' distances, and its median over the
  // frames. Spikes, swaps and shifted markers, a minority of a frame's, and the pull they give the
  // least-squares pose, hardly move it; a body that is not the subject's moves nearly every marker.
  {
    std::vector<double> frame_q25, d;
    const int step = std::max(1, n / 1000);
    for (int f = 0; f < n; f += step) {
      if (valid_count[static_cast<std::size_t>(f)] == 0) continue;
      gather(take, result.match.take_column, f, obs, valid);
      probe.evaluate(std::span<const double>(result.motion.frame(f), static_cast<std::size_t>(nc)));
      d.clear();
      for (int m = 0; m < nm; ++m)
        if (valid[static_cast<std::size_t>(m)]) d.push_back((probe.markers_lab()[m] - obs[static_cast<std::size_t>(m)]).norm());
      const auto q = d.begin() + static_cast<std::ptrdiff_t>((d.size() - 1) / 4);
      std::nth_element(d.begin(), q, d.end());
      frame_q25.push_back(*q);
    }
    if (!frame_q25.empty()) {
      const auto mid = frame_q25.begin() + static_cast<std::ptrdiff_t>(frame_q25.size() / 2);
      std::nth_element(frame_q25.begin(), mid, frame_q25.end());
      s.marker_distance_q25 = *mid;
    }
  }
  s.mean_iterations = solved > 0 ? iters / solved : 0.0;
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace

}  // namespace kinrepair
