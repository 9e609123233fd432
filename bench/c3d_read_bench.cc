// C3D read speed on a generated studio-sized take: 120 markers x 60000 frames (500 s at 120 Hz)
// plus 16 analog channels x 10 samples per frame, Intel float: about 192 MB.
//
//   build/bench/c3d_read_bench --benchmark_repetitions=5
//
// The file is written once to /tmp (kept between runs; rewritten when its size is wrong).
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>

#include "kinrepair/core/file_io.h"
#include "kinrepair/io/c3d.h"

namespace {

using namespace kinrepair;

constexpr int kMarkers = 120;
constexpr int kFrames = 60000;
constexpr int kChannels = 16;
constexpr int kSamples = 10;

const std::filesystem::path& bench_file() {
  static const std::filesystem::path path =
      std::filesystem::temp_directory_path() / "kinrepair_c3d_bench.c3d";
  return path;
}

c3d::C3dFile make_take() {
  MarkerTake one(1, kMarkers);
  for (int m = 0; m < kMarkers; ++m) one.labels[m] = "subject:M" + std::to_string(m);
  one.rate = 120.0;
  one.source_units = "mm";
  c3d::C3dFile f = c3d::from_marker_take(one);
  f.points.resize(kFrames, kMarkers);
  // Smooth trajectories with a few gaps, camera masks and residuals like a real take.
  for (int fr = 0; fr < kFrames; ++fr) {
    for (int m = 0; m < kMarkers; ++m) {
      const std::size_t i = f.points.index(fr, m);
      if ((fr / 50 + m) % 97 == 0) continue;  // missing
      const double t = fr / 120.0;
      float* p = f.points.position(fr, m);
      p[0] = static_cast<float>(1000.0 * std::sin(0.3 * t + m));
      p[1] = static_cast<float>(500.0 * std::cos(0.2 * t + m));
      p[2] = static_cast<float>(900.0 + 10.0 * m);
      f.points.residual[i] = 0.1f * ((fr + m) % 20);
      f.points.cameras[i] = static_cast<std::uint8_t>((fr * 7 + m) & 0xFF);
    }
  }
  f.analog.frames = kFrames;
  f.analog.channels = kChannels;
  f.analog.samples_per_frame = kSamples;
  f.analog_rate = 1200.0;
  f.analog.raw.resize(static_cast<std::size_t>(kFrames) * kChannels * kSamples);
  for (std::size_t i = 0; i < f.analog.raw.size(); ++i)
    f.analog.raw[i] = static_cast<float>(i % 4096) - 2048.0f;
  return f;
}

const std::string& bench_bytes() {
  static const std::string bytes = [] {
    const std::string fresh = c3d::serialize(make_take());
    std::error_code ec;
    if (std::filesystem::file_size(bench_file(), ec) != fresh.size())
      write_file_atomically(bench_file(), fresh);
    return fresh;
  }();
  return bytes;
}

// Parsing from a memory buffer: header, parameters, all samples decoded.
void BM_C3dParse(benchmark::State& state) {
  const std::string& bytes = bench_bytes();
  for (auto _ : state) {
    c3d::C3dFile f = c3d::parse(bytes, "bench.c3d");
    benchmark::DoNotOptimize(f.points.xyz.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(bytes.size()));
}
BENCHMARK(BM_C3dParse)->Unit(benchmark::kMillisecond)->UseRealTime();

// What the CLI does: read the file from disk (page cache) and convert to a MarkerTake in metres.
void BM_C3dReadToMarkerTake(benchmark::State& state) {
  const std::size_t size = bench_bytes().size();
  for (auto _ : state) {
    const c3d::C3dFile f = c3d::read(bench_file());
    MarkerTake take = c3d::to_marker_take(f);
    benchmark::DoNotOptimize(take.positions().data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) * static_cast<std::int64_t>(size));
}
BENCHMARK(BM_C3dReadToMarkerTake)->Unit(benchmark::kMillisecond)->UseRealTime();

// Writing back (serialize only, no disk).
void BM_C3dSerialize(benchmark::State& state) {
  const c3d::C3dFile f = c3d::parse(bench_bytes(), "bench.c3d");
  for (auto _ : state) {
    std::string out = c3d::serialize(f);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(bench_bytes().size()));
}
BENCHMARK(BM_C3dSerialize)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
