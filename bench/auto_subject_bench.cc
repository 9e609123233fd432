// Speed of the automatic subject (build_auto_subject, calibrate/auto_subject.h): the bar is at most 10 s
// for a 5000-frame take. On the real CMU take 135_02 (5202 frames, 41 markers, gaps) and on a made
// 10,000-frame take (the cmu41 template on the procedural walk, 0.3 mm noise, every sample valid).
// Arg: sampled frames (1500: the default AutoSubjectOptions::sample_frames; 0: every frame of the take,
// the cost when the sample is not the limit). Figures and command: docs/performance.md.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "kinrepair/calibrate/auto_subject.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/synth/template_motion.h"

namespace kinrepair {
namespace {

void run(benchmark::State& state, const MarkerTake& take) {
  if (take.num_frames() == 0) return state.SkipWithError("no data");
  AutoSubjectOptions o;
  o.sample_frames = state.range(0) > 0 ? static_cast<int>(state.range(0)) : take.num_frames();
  AutoSubjectReport last;
  for (auto _ : state) {
    const AutoSubject a = build_auto_subject(take, o);
    last = a.report;
    benchmark::DoNotOptimize(a.subject.layout.markers.data());
  }
  state.counters["frames"] = take.num_frames();
  state.counters["segments"] = static_cast<double>(last.segments.size());
  state.counters["rms_mm"] = 1e3 * last.marker_rms;
}

void BM_AutoSubjectReal135_02(benchmark::State& state) {
  static const MarkerTake take = [] {
    try {
      return c3d::to_marker_take(c3d::read(std::filesystem::path(KINREPAIR_DATA_DIR) / "takes/cmu-135_02/135_02.c3d"));
    } catch (const std::exception&) {
      return MarkerTake();
    }
  }();
  run(state, take);
}
BENCHMARK(BM_AutoSubjectReal135_02)->ArgName("sample")->Arg(1500)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_AutoSubjectMade10k(benchmark::State& state) {
  static const MarkerTake take = [] {
    const Subject s = load_template("cmu41");
    synth::TemplateMotionOptions o;
    o.frames = 10000;
    return synth::make_template_take(s, synth::make_template_motion(s, o), 0.0003, 1);
  }();
  run(state, take);
}
BENCHMARK(BM_AutoSubjectMade10k)->ArgName("sample")->Arg(1500)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace kinrepair

BENCHMARK_MAIN();
