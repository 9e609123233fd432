// End-to-end speed of the repair (docs/performance.md): CMU take 135_02 played forward then backward
// (10,404 frames at 120 Hz, 41 markers), the cmu41 template as subject, corrupted by a fixed rule
// (a 0.5 s gap per marker every 1000 frames, staggered, and a 40-frame swap of two neighbouring
// markers every 1000 frames). Counters: frames/s of the whole repair and seconds per stage, as the
// paper's performance table. `repair_bench --write-take PATH` also writes that take as a C3D for timing
// the command line (`kinrepair repair PATH --template cmu41 -o out.c3d`).
#include <benchmark/benchmark.h>

#include <filesystem>
#include <memory>

#include <cstdio>
#include <cstring>
#include <string>

#include "kinrepair/calibrate/template.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/neural/neural_reference.h"
#include "kinrepair/repair/repair.h"

namespace kinrepair {
namespace {

struct Fixture {
  Subject subject;
  MarkerTake take;
  bool ok = false;
};

const Fixture& fixture() {
  static Fixture fx = [] {
    Fixture f;
    try {
      const MarkerTake clean =
          c3d::to_marker_take(c3d::read(std::string(KINREPAIR_DATA_DIR) + "/takes/cmu-135_02/135_02.c3d"));
      const int n = clean.num_frames(), m = clean.num_markers();
      f.take.resize(2 * n, m);
      f.take.labels = clean.labels;
      f.take.rate = clean.rate;
      for (int t = 0; t < 2 * n; ++t) {
        const int src = t < n ? t : 2 * n - 1 - t;
        for (int k = 0; k < m; ++k)
          if (clean.valid(src, k)) f.take.set(t, k, clean.position(src, k));
      }
      for (int k = 0; k < m; ++k)
        for (int start = 100 + 23 * k; start + 60 < 2 * n; start += 1000)
          for (int t = start; t < start + 60; ++t) f.take.set_valid(t, k, false);
      for (int start = 500, pair = 0; start + 40 < 2 * n; start += 1000, ++pair) {
        const int a = (2 * pair) % (m - 1), b = a + 1;
        for (int t = start; t < start + 40; ++t) std::swap(f.take.position(t, a), f.take.position(t, b));
      }
      f.subject = load_template("cmu41");
      f.ok = true;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "repair_bench: %s\n", e.what());
    }
    return f;
  }();
  return fx;
}

// range(0): threads; range(1): 1 = the neural reference (the shipped cmu41 model), 0 = the robust solve;
// range(2): 0 = the robust solve without its prior for partly observed limbs (what that costs), 1 = the
// defaults, 2 = the prior for limbs only (without its trunk rule, prior_trunk_min_markers), 3 = the
// defaults without the hidden markers' fills (hidden_fill_max_s), 4 = the defaults without the
// pose-dependent offsets (pose_offset_ridge), 5 = the defaults without the refill pass (refill_passes),
// 6 = the defaults without the own-body alignment (body_fit_min_markers), 7 = the defaults without the
// path test for label swaps (DetectOptions::path_swap_min_far_fraction).
void BM_RepairTake(benchmark::State& state) {
  const Fixture& fx = fixture();
  if (!fx.ok) {
    state.SkipWithError("needs ../shared/data/takes/cmu-135_02 (KINREPAIR_DATA_DIR)");
    return;
  }
  RepairOptions options;
  options.run.num_threads = static_cast<int>(state.range(0));
  if (state.range(2) == 0) options.robust.prior_weight = 0.0;
  if (state.range(2) == 2) options.robust.prior_trunk_min_markers = 0;
  if (state.range(2) == 3) options.robust.hidden_fill_max_s = 0.0;
  if (state.range(2) == 4) options.fill.pose_offset_ridge = 0.0;
  if (state.range(2) == 5) options.refill_passes = 0;
  if (state.range(2) == 6) options.fill.body_fit_min_markers = 0;
  if (state.range(2) == 7) options.detect.path_swap_min_far_fraction = 2.0;
  std::unique_ptr<NeuralReference> neural;
  if (state.range(1) == 1) {
    if (!std::filesystem::exists(default_model_path("cmu41"))) {
      state.SkipWithError("no shipped cmu41 model (models/cmu41.krnn)");
      return;
    }
    neural = std::make_unique<NeuralReference>(NeuralReference::with_default_model("cmu41"));
  }
  RepairTimings sum;
  int runs = 0;
  for (auto _ : state) {
    const RepairResult r = repair_take(fx.subject, fx.take, options, neural.get());
    benchmark::DoNotOptimize(r.repaired.positions().data());
    sum.ordinary_solve += r.seconds.ordinary_solve;
    sum.reference += r.seconds.reference;
    sum.detect += r.seconds.detect;
    sum.fill += r.seconds.fill;
    sum.refill_solve += r.seconds.refill_solve;
    sum.final_solve += r.seconds.final_solve;
    sum.total += r.seconds.total;
    ++runs;
  }
  const double frames = fx.take.num_frames();
  state.counters["frames_per_s"] = runs * frames / sum.total;
  state.counters["ordinary_s"] = sum.ordinary_solve / runs;
  state.counters["reference_s"] = sum.reference / runs;
  state.counters["detect_s"] = sum.detect / runs;
  state.counters["fill_s"] = sum.fill / runs;
  state.counters["refill_s"] = sum.refill_solve / runs;
  state.counters["final_s"] = sum.final_solve / runs;
}
BENCHMARK(BM_RepairTake)
    ->Args({1, 0, 1})
    ->Args({2, 0, 1})
    ->Args({1, 1, 1})
    ->Args({2, 1, 1})
    ->Args({1, 0, 0})
    ->Args({2, 0, 0})
    ->Args({2, 0, 2})
    ->Args({2, 0, 3})
    ->Args({2, 0, 4})
    ->Args({2, 0, 5})
    ->Args({2, 0, 6})
    ->Args({2, 0, 7})
    ->ArgNames({"threads", "neural", "prior"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace kinrepair

int main(int argc, char** argv) {
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::strcmp(argv[i], "--write-take") == 0) {
      const auto& fx = kinrepair::fixture();
      if (!fx.ok) return 1;
      kinrepair::c3d::write(argv[i + 1], kinrepair::c3d::from_marker_take(fx.take));
      std::printf("wrote %s: %d frames, %d markers\n", argv[i + 1], fx.take.num_frames(), fx.take.num_markers());
      return 0;
    }
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
