// Forward kinematics and ASF/AMC/BVH throughput for the CMU 31-joint skeleton.
//   build/bench/fk_bench [--benchmark_filter=Fk]
// Uses takes/cmu-135_02 from the shared data when present; otherwise a generated 31-joint skeleton
// with random poses (same joint and channel counts).
#include <benchmark/benchmark.h>

#include <filesystem>
#include <random>

#include "kinrepair/core/file_io.h"
#include "kinrepair/io/asf_amc.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/skeleton/euler.h"
#include "kinrepair/skeleton/forward_kinematics.h"

namespace {

using namespace kinrepair;

const std::filesystem::path kAsf = std::filesystem::path(KINREPAIR_DATA_DIR) / "takes/cmu-135_02/135.asf";
const std::filesystem::path kAmc = std::filesystem::path(KINREPAIR_DATA_DIR) / "takes/cmu-135_02/135_02.amc";

struct Data {
  AsfSkeleton asf;
  Motion motion;
  std::string amc_text;
};

// A 31-joint tree with CMU-like channels (root 6, the rest 1-3 rotations, bone axes) and random poses.
Data generated() {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Joint> joints(31);
  for (int j = 0; j < 31; ++j) {
    Joint& jt = joints[static_cast<std::size_t>(j)];
    jt.name = "j" + std::to_string(j);
    jt.parent = j == 0 ? -1 : (j - 1) / 2;
    jt.offset = {u(rng), u(rng), u(rng)};
    jt.pre_rotation = euler_to_matrix({Axis::kZ, Axis::kY, Axis::kX}, {u(rng), u(rng), u(rng)});
    jt.post_rotation = jt.pre_rotation.transpose();
    jt.channels = j == 0 ? std::vector<Dof>{Dof::kTx, Dof::kTy, Dof::kTz, Dof::kRz, Dof::kRy, Dof::kRx}
                         : std::vector<Dof>{Dof::kRz, Dof::kRy};
  }
  Data d;
  d.asf.skeleton = Skeleton(joints, 0.05);
  d.motion = Motion(5000, d.asf.skeleton.num_channels(), 1.0 / 120);
  for (double& v : d.motion.values) v = u(rng);
  return d;
}

const Data& data() {
  static const Data d = [] {
    if (!std::filesystem::exists(kAsf) || !std::filesystem::exists(kAmc)) return generated();
    Data r;
    r.asf = read_asf(kAsf);
    r.amc_text = read_file(kAmc);
    r.motion = parse_amc(r.amc_text, kAmc.string(), r.asf).motion;
    return r;
  }();
  return d;
}

// One frame at a time through the allocation-free entry point (what a per-frame solver does).
void BM_FkFrame(benchmark::State& state) {
  const Data& d = data();
  std::vector<RigidTransform> g(static_cast<std::size_t>(d.asf.skeleton.num_joints()));
  int f = 0;
  for (auto _ : state) {
    forward_kinematics(d.asf.skeleton, d.motion.frame(f), g.data());
    benchmark::DoNotOptimize(g.data());
    if (++f == d.motion.num_frames) f = 0;
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["joints"] = d.asf.skeleton.num_joints();
}
BENCHMARK(BM_FkFrame);

// Whole motion into one frames x joints array.
void BM_FkMotion(benchmark::State& state) {
  const Data& d = data();
  for (auto _ : state) {
    auto g = forward_kinematics(d.asf.skeleton, d.motion);
    benchmark::DoNotOptimize(g.data());
  }
  state.counters["frames/s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * d.motion.num_frames, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_FkMotion)->Unit(benchmark::kMillisecond);

void BM_AmcParse(benchmark::State& state) {
  const Data& d = data();
  if (d.amc_text.empty()) {
    state.SkipWithError("shared data not found");
    return;
  }
  for (auto _ : state) {
    AmcFile amc = parse_amc(d.amc_text, "bench.amc", d.asf);
    benchmark::DoNotOptimize(amc.motion.values.data());
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * d.amc_text.size()));
}
BENCHMARK(BM_AmcParse)->Unit(benchmark::kMillisecond);

// AMC motion -> BVH text (Euler re-expression of every bone with an axis) and back.
void BM_BvhFormatParse(benchmark::State& state) {
  const Data& d = data();
  std::size_t bytes = 0;
  for (auto _ : state) {
    const std::string text = format_bvh(d.asf.skeleton, d.motion);
    BvhFile f = parse_bvh(text, "bench.bvh");
    benchmark::DoNotOptimize(f.motion.values.data());
    bytes += text.size();
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(bytes));
  state.counters["frames/s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * d.motion.num_frames, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_BvhFormatParse)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
