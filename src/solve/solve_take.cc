#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "kinrepair/core/error.h"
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
  if (warmup_frames < 0) bad(fmt::format("warmup_frames must be >= 0, got {}", warmup_frames));
  if (num_threads < 0) bad(fmt::format("num_threads must be >= 0, got {}", num_threads));
}

std::string SolveSummary::to_string() const {
  const double fps = seconds > 0.0 ? frames / seconds : 0.0;
  return fmt::format("{} frames, marker RMS {:.2f} mm (max frame {:.2f} mm), {:.2f} iterations/frame, {} bridged, "
                     "{} not converged, {:.3f} s ({:.0f} frames/s, {} threads)",
                     frames, marker_rms * 1e3, max_frame_rms * 1e3, mean_iterations, bridged_frames,
                     unconverged_frames, seconds, fps, threads);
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

}  // namespace

SolveResult solve_take(const Subject& subject, const MarkerTake& take, const SolveOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  options.validate();
  subject.validate();
  const int nm = subject.layout.num_markers(), nc = subject.skeleton.num_channels();
  if (!options.marker_weights.empty() && options.marker_weights.size() != static_cast<std::size_t>(nm))
    throw Error(fmt::format("solve options: {} marker weights for {} layout markers", options.marker_weights.size(), nm));
  SolveResult result;
  MatchOptions match_options;
  match_options.allow_missing = options.allow_missing_markers;
  result.match = match_markers(subject.layout, take, match_options);
  const int n = take.num_frames();
  result.motion = Motion(n, nc, take.rate > 0.0 ? 1.0 / take.rate : 0.0);
  result.rms.assign(static_cast<std::size_t>(n), 0.0);
  result.iterations.assign(static_cast<std::size_t>(n), 0);
  result.flags.assign(static_cast<std::size_t>(n), 0);
  std::vector<int> valid_count(static_cast<std::size_t>(n), 0);
  // Fails early (frozen channel range) before the threads start.
  SolveWorkspace probe(subject, options);

  // Fixed chunks: the work of chunk k depends only on k, never on which thread runs it.
  const int chunk = options.chunk_frames;
  const int chunks = (n + chunk - 1) / chunk;
  auto solve_chunk = [&](int k) {
    const int begin = k * chunk, end = std::min(n, begin + chunk);
    const int start = std::max(0, begin - options.warmup_frames);
    SolveWorkspace ws(subject, options);
    std::vector<Eigen::Vector3d> obs(static_cast<std::size_t>(nm), Eigen::Vector3d::Zero());
    std::vector<std::uint8_t> valid(static_cast<std::size_t>(nm), 0);
    std::vector<double> q(static_cast<std::size_t>(nc), 0.0);
    bool warm = false;
    for (int f = start; f < end; ++f) {
      gather(take, result.match.take_column, f, obs, valid);
      FrameSolve fs;
      std::uint8_t flags = 0;
      if (!warm) {
        // Cold start at the first solvable frame: standard pose, more iterations, no prior.
        int count = 0;
        for (std::uint8_t v : valid) count += v;
        if (count >= options.min_valid_markers) {
          initial_pose(subject, obs, valid, q, ws);
          fs = solve_frame_impl(ws.impl(), obs, valid, q, q, options, options.cold_max_iterations, false);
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
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, chunks, 1), [&](const tbb::blocked_range<int>& r) {
      for (int k = r.begin(); k != r.end(); ++k) solve_chunk(k);
    });
  });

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
  s.mean_iterations = solved > 0 ? iters / solved : 0.0;
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace kinrepair
