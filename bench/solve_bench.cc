// Solver speed on a real skeleton: CMU subject 135 (31 joints, 62 channels, ASF) with a 41-marker layout
// made from take 135_02 (each C3D marker rigidly attached to the joint of its nearest bone at the first
// frame), markers synthesised by skinning the 135_02 AMC motion (clamped into the ASF limits, so that an
// exact solution exists) plus 1 mm Gaussian noise. See docs/solve.md for the figures and commands.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <random>

#include "kinrepair/calibrate/template.h"
#include "kinrepair/io/asf_amc.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/skeleton/forward_kinematics.h"
#include "kinrepair/solve/solver.h"
#include "kinrepair/subject/skinning.h"

namespace kinrepair {
namespace {

struct Fixture {
  Subject subject;
  Motion truth;
  MarkerTake take;
  bool ok = false;
};

// Distance from p to the segment a-b.
double segment_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

const Fixture& fixture() {
  static Fixture fx = [] {
    Fixture f;
    const std::string dir = std::string(KINREPAIR_DATA_DIR) + "/takes/cmu-135_02/";
    try {
      const AsfSkeleton asf = read_asf(dir + "135.asf");
      AmcFile amc = read_amc(dir + "135_02.amc", asf);
      const MarkerTake c3d_take = c3d::to_marker_take(c3d::read(dir + "135_02.c3d"));
      const Skeleton& sk = asf.skeleton;
      f.subject.name = "cmu-135 (nearest-bone layout)";
      f.subject.skeleton = sk;
      f.subject.lab.scale = sk.metres_per_unit();
      // This take's lab: skeleton (x, y, z) -> lab (z, x, y) (Y up -> Z up, turned 90 degrees about Z).
      f.subject.lab.rotation << 0, 0, 1, 1, 0, 0, 0, 1, 0;
      // The motion within the limits.
      for (int fr = 0; fr < amc.motion.num_frames; ++fr)
        for (int c = 0; c < sk.num_channels(); ++c)
          amc.motion.at(fr, c) = std::clamp(amc.motion.at(fr, c), sk.channel_limit(c).lo, sk.channel_limit(c).hi);
      f.truth = amc.motion;
      // Layout: nearest bone (joint origin to child origin / end site) at the first frame with every marker.
      int f0 = 0;
      while (f0 < c3d_take.num_frames()) {
        bool all = true;
        for (int m = 0; m < c3d_take.num_markers(); ++m) all = all && c3d_take.valid(f0, m);
        if (all) break;
        ++f0;
      }
      std::vector<RigidTransform> g(static_cast<std::size_t>(sk.num_joints()));
      forward_kinematics(sk, f.truth.frame(f0), g.data());
      for (int m = 0; m < c3d_take.num_markers(); ++m) {
        const Eigen::Vector3d p = f.subject.lab.to_skeleton(c3d_take.position(f0, m));
        int best = 0;
        double best_d = 1e300;
        for (int j = 0; j < sk.num_joints(); ++j) {
          std::vector<Eigen::Vector3d> ends;
          for (int c : sk.children(j)) ends.push_back(g[static_cast<std::size_t>(c)].translation);
          if (sk.joint(j).end_site) ends.push_back(g[static_cast<std::size_t>(j)].apply(*sk.joint(j).end_site));
          if (ends.empty()) ends.push_back(g[static_cast<std::size_t>(j)].translation);
          for (const auto& e : ends) {
            // Joints without channels (hip joints) would take markers that their child moves.
            const double d = segment_distance(p, g[static_cast<std::size_t>(j)].translation, e);
            if (sk.joint(j).num_channels() > 0 && d < best_d) best_d = d, best = j;
          }
        }
        const Eigen::Vector3d local = g[static_cast<std::size_t>(best)].inverse().apply(p);
        f.subject.layout.markers.push_back(
            {std::string(strip_subject_prefix(c3d_take.labels[static_cast<std::size_t>(m)])), {{best, 1.0, local}}});
      }
      f.subject.validate();
      // Synthetic markers with 1 mm noise.
      f.take = skin_markers(f.subject, f.truth);
      std::mt19937 rng(42);
      std::normal_distribution<double> noise(0.0, 0.001);
      for (auto& p : f.take.positions()) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      f.ok = true;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "solve_bench: cannot load the CMU 135_02 data: %s\n", e.what());
    }
    return f;
  }();
  return fx;
}

// The whole take with solve_take (threads = range(0)).
void BM_SolveTake(benchmark::State& state) {
  const Fixture& f = fixture();
  if (!f.ok) return state.SkipWithError("no data");
  SolveOptions o;
  o.num_threads = static_cast<int>(state.range(0));
  o.chunk_handover = state.range(1) != 0;
  SolveSummary last;
  double seconds = 0.0;
  for (auto _ : state) {
    const SolveResult r = solve_take(f.subject, f.take, o);
    last = r.summary;
    seconds += r.summary.seconds;
    benchmark::DoNotOptimize(r.motion.values.data());
  }
  const double frames = static_cast<double>(f.take.num_frames()) * static_cast<double>(state.iterations());
  state.counters["frames/s"] = frames / seconds;
  state.counters["us/frame"] = 1e6 * seconds / frames;
  state.counters["iter/frame"] = last.mean_iterations;
  state.counters["rms_mm"] = last.marker_rms * 1e3;
  state.SetLabel(last.to_string());
}
// Args: threads, chunk handover (0 / 1, side by side).
BENCHMARK(BM_SolveTake)
    ->ArgNames({"threads", "handover"})
    ->Args({1, 1})
    ->Args({2, 0})
    ->Args({2, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(2.0);

// The real take 135_02 (41 CMU markers, gaps, Vicon's own noise) with the shipped cmu41 template: the
// end-to-end solve the CLI runs (args: threads, chunk handover).
void BM_SolveTakeReal(benchmark::State& state) {
  static const MarkerTake take = [] {
    try {
      return c3d::to_marker_take(c3d::read(std::filesystem::path(KINREPAIR_DATA_DIR) / "takes/cmu-135_02/135_02.c3d"));
    } catch (const std::exception&) {
      return MarkerTake();
    }
  }();
  if (take.num_frames() == 0) return state.SkipWithError("no data");
  static const Subject subject = load_template("cmu41");
  SolveOptions o;
  o.num_threads = static_cast<int>(state.range(0));
  o.chunk_handover = state.range(1) != 0;
  SolveSummary last;
  double seconds = 0.0;
  for (auto _ : state) {
    const SolveResult r = solve_take(subject, take, o);
    last = r.summary;
    seconds += r.summary.seconds;
    benchmark::DoNotOptimize(r.motion.values.data());
  }
  const double frames = static_cast<double>(take.num_frames()) * static_cast<double>(state.iterations());
  state.counters["frames/s"] = frames / seconds;
  state.counters["us/frame"] = 1e6 * seconds / frames;
  state.counters["iter/frame"] = last.mean_iterations;
  state.counters["rms_mm"] = last.marker_rms * 1e3;
  state.SetLabel(last.to_string());
}
BENCHMARK(BM_SolveTakeReal)
    ->ArgNames({"threads", "handover"})
    ->Args({2, 0})
    ->Args({2, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(2.0);

// The solve of the calibration's first round (calibrate/from_markers.h): every 26th frame of the real
// take 135_02 (201 frames) solved with chunks of one frame, no warm-up, each frame a robust cold start,
// on 2 threads with the cmu41 template. Per-chunk setup weighs most here.
void BM_SolveTakeRealSampled(benchmark::State& state) {
  static const MarkerTake take = [] {
    try {
      const MarkerTake full =
          c3d::to_marker_take(c3d::read(std::filesystem::path(KINREPAIR_DATA_DIR) / "takes/cmu-135_02/135_02.c3d"));
      const int n = (full.num_frames() + 25) / 26;
      MarkerTake t(n, full.num_markers());
      t.labels = full.labels;
      for (int i = 0; i < n; ++i)
        for (int c = 0; c < full.num_markers(); ++c)
          if (full.valid(26 * i, c)) t.set(i, c, full.position(26 * i, c));
      return t;
    } catch (const std::exception&) {
      return MarkerTake();
    }
  }();
  if (take.num_frames() == 0) return state.SkipWithError("no data");
  static const Subject subject = load_template("cmu41");
  SolveOptions o;
  o.num_threads = 2;
  o.chunk_frames = 1;
  o.warmup_frames = 0;
  o.allow_missing_markers = true;
  SolveSummary last;
  for (auto _ : state) {
    const SolveResult r = solve_take(subject, take, o);
    last = r.summary;
    benchmark::DoNotOptimize(r.motion.values.data());
  }
  state.counters["frames"] = take.num_frames();
  state.counters["rms_mm"] = last.marker_rms * 1e3;
}
BENCHMARK(BM_SolveTakeRealSampled)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

// Building a workspace for the cmu41 template from the subject (the whole analysis included).
void BM_SolveWorkspaceBuild(benchmark::State& state) {
  const Subject subject = load_template("cmu41");
  const SolveOptions o;
  for (auto _ : state) {
    SolveWorkspace ws(subject, o);
    benchmark::DoNotOptimize(&ws);
  }
}
BENCHMARK(BM_SolveWorkspaceBuild)->Unit(benchmark::kMicrosecond);

// Frame by frame with one workspace, warm-started from the previous frame (one thread, no chunks).
void BM_SolveFrameWarm(benchmark::State& state) {
  const Fixture& f = fixture();
  if (!f.ok) return state.SkipWithError("no data");
  SolveOptions o;
  SolveWorkspace ws(f.subject, o);
  const int nm = f.subject.layout.num_markers();
  std::vector<std::uint8_t> valid(static_cast<std::size_t>(nm), 1);
  std::vector<double> q(f.truth.frame(0), f.truth.frame(0) + f.truth.num_channels);
  int frame = 1;
  double iterations = 0.0;
  for (auto _ : state) {
    const FrameSolve r = solve_frame(
        f.subject, std::span<const Eigen::Vector3d>(&f.take.position(frame, 0), static_cast<std::size_t>(nm)), valid,
        q, q, o, ws);
    iterations += r.iterations;
    if (++frame == f.take.num_frames()) frame = 1;
  }
  state.counters["iter/frame"] = iterations / static_cast<double>(state.iterations());
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SolveFrameWarm)->Unit(benchmark::kMicrosecond)->MinTime(1.0);

// One FK + skinning of the 41 markers (the cost of evaluating a trial step).
void BM_EvaluatePose(benchmark::State& state) {
  const Fixture& f = fixture();
  if (!f.ok) return state.SkipWithError("no data");
  SolveWorkspace ws(f.subject);
  const std::span<const double> q(f.truth.frame(100), static_cast<std::size_t>(f.truth.num_channels));
  for (auto _ : state) {
    ws.evaluate(q);
    benchmark::DoNotOptimize(ws.markers_lab());
  }
}
BENCHMARK(BM_EvaluatePose)->Unit(benchmark::kNanosecond);

// One LM iteration in full: evaluate + normal equations + factorisation + trial evaluate (a solve capped
// at one iteration from a start 0.01 rad off the truth).
void BM_OneIteration(benchmark::State& state) {
  const Fixture& f = fixture();
  if (!f.ok) return state.SkipWithError("no data");
  SolveOptions o;
  o.max_iterations = 1;
  SolveWorkspace ws(f.subject, o);
  const int nm = f.subject.layout.num_markers();
  std::vector<std::uint8_t> valid(static_cast<std::size_t>(nm), 1);
  std::vector<double> start(f.truth.frame(100), f.truth.frame(100) + f.truth.num_channels), q(start.size());
  for (double& v : start) v += 0.01;
  const std::span<const Eigen::Vector3d> obs(&f.take.position(100, 0), static_cast<std::size_t>(nm));
  for (auto _ : state) {
    solve_frame(f.subject, obs, valid, start, q, o, ws);
    benchmark::DoNotOptimize(q.data());
  }
}
BENCHMARK(BM_OneIteration)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace kinrepair

BENCHMARK_MAIN();
