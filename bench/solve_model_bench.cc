// The solver's model / data split (SolveModel, SolveWorkspace; docs/performance.md): what the analysis
// of a subject costs and what sharing one model saves, on the shipped cmu41 template (41 markers) and
// the real take 135_02. Figures against the library before the split are in solve_bench
// (BM_SolveWorkspaceBuild, BM_SolveTakeReal, BM_SolveTakeRealSampled).
#include <benchmark/benchmark.h>

#include <filesystem>

#include "kinrepair/calibrate/template.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/solve/solver.h"

namespace kinrepair {
namespace {

const Subject& cmu41() {
  static const Subject subject = load_template("cmu41");
  return subject;
}

// The analysis alone (the cold start's stages are built on first use and not counted here).
void BM_SolveModelBuild(benchmark::State& state) {
  const SolveOptions o;
  for (auto _ : state) {
    SolveModel model(cmu41(), o);
    benchmark::DoNotOptimize(&model);
  }
}
BENCHMARK(BM_SolveModelBuild)->Unit(benchmark::kMicrosecond);

// A workspace from a shared model: buffers only.
void BM_SolveWorkspaceFromModel(benchmark::State& state) {
  const SolveModel model(cmu41());
  for (auto _ : state) {
    SolveWorkspace ws(model);
    benchmark::DoNotOptimize(&ws);
  }
}
BENCHMARK(BM_SolveWorkspaceFromModel)->Unit(benchmark::kMicrosecond);

// The real take with a prebuilt model (solve_take(model, ...)), as a caller that solves one subject
// several times does; BM_SolveTakeReal in solve_bench builds it per call (args: threads, handover).
void BM_SolveTakeRealSharedModel(benchmark::State& state) {
  static const MarkerTake take = [] {
    try {
      return c3d::to_marker_take(c3d::read(std::filesystem::path(KINREPAIR_DATA_DIR) / "takes/cmu-135_02/135_02.c3d"));
    } catch (const std::exception&) {
      return MarkerTake();
    }
  }();
  if (take.num_frames() == 0) return state.SkipWithError("no data");
  SolveOptions o;
  o.num_threads = static_cast<int>(state.range(0));
  o.chunk_handover = state.range(1) != 0;
  const SolveModel model(cmu41(), o);
  for (auto _ : state) {
    const SolveResult r = solve_take(model, take, o);
    benchmark::DoNotOptimize(r.motion.values.data());
  }
}
BENCHMARK(BM_SolveTakeRealSharedModel)
    ->ArgNames({"threads", "handover"})
    ->Args({2, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(2.0);

}  // namespace
}  // namespace kinrepair

BENCHMARK_MAIN();
