// Neural solver inference speed (docs/neural.md): the Eigen forward pass of the shipped model
// (models/cmu41.krnn; a random model of the same size when it is absent) and the whole network part
// of the reference (torso frames, features, forward, re-orthogonalisation, back to skeleton space),
// in frames per second.
//   build/bench/neural_bench --benchmark_filter='Forward/2|Markers/2'
#include <benchmark/benchmark.h>

#include <filesystem>
#include <memory>
#include <random>

#include "kinrepair/calibrate/template.h"
#include "kinrepair/neural/model.h"
#include "kinrepair/neural/neural_reference.h"
#include "kinrepair/subject/skinning.h"
#include "kinrepair/synth/template_motion.h"

namespace {

using namespace kinrepair;

std::shared_ptr<const NeuralModel> bench_model() {
  static std::shared_ptr<const NeuralModel> model = [] {
    if (std::filesystem::exists(default_model_path("cmu41")))
      return std::make_shared<const NeuralModel>(load_default_model("cmu41"));
    std::fprintf(stderr, "no shipped model: a random 41-marker model of width 512, 3 blocks\n");
    NeuralModel m;
    m.marker_set = "random";
    const Subject t = load_template("cmu41");
    for (const LayoutMarker& lm : t.layout.markers) {
      m.markers.push_back(lm.label);
      m.attachments.push_back({{t.skeleton.joint(lm.attachments[0].joint).name, 1.0}});
    }
    for (const Joint& j : t.skeleton.joints()) {
      m.joints.push_back(j.name);
      m.parents.push_back(j.parent);
    }
    m.torso_markers = {"C7", "T10", "CLAV", "STRN"};
    m.torso_layout = {{0, 0.2, -0.1}, {0, 0, -0.1}, {0, 0.2, 0.1}, {0, 0.05, 0.1}};
    m.width = 512;
    m.blocks = 3;
    m.input_mean = Eigen::VectorXf::Zero(m.num_inputs());
    m.input_std = Eigen::VectorXf::Ones(m.num_inputs());
    m.output_mean = Eigen::VectorXf::Zero(m.num_outputs());
    m.output_std = Eigen::VectorXf::Ones(m.num_outputs());
    m.allocate_layers();
    std::mt19937 rng(1);
    std::normal_distribution<float> d(0.0f, 0.03f);
    for (NeuralLayer& l : m.layers) l.weight = l.weight.unaryExpr([&](float) { return d(rng); });
    return std::make_shared<const NeuralModel>(std::move(m));
  }();
  return model;
}

void BM_NeuralForward(benchmark::State& state) {
  const auto model = bench_model();
  const int frames = 4096;
  std::vector<float> in(static_cast<std::size_t>(frames) * model->num_inputs(), 0.1f),
      out(static_cast<std::size_t>(frames) * model->num_outputs());
  for (auto _ : state) {
    model->forward(in.data(), frames, out.data(), static_cast<int>(state.range(0)));
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * frames);
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(state.iterations()) * frames,
                                                  benchmark::Counter::kIsRate);
}
BENCHMARK(BM_NeuralForward)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

void BM_NeuralMarkers(benchmark::State& state) {
  const NeuralReference ref(bench_model());
  const Subject subject = load_template("cmu41");
  synth::TemplateMotionOptions o;
  o.frames = 4096;
  const MarkerTake take = skin_markers(subject, synth::make_template_motion(subject, o));
  for (auto _ : state) {
    const JointTrajectory t =
        ref.solve_markers(subject, take.positions(), take.valid_mask(), take.num_frames(), static_cast<int>(state.range(0)));
    benchmark::DoNotOptimize(t.at(0, 0));
  }
  state.SetItemsProcessed(state.iterations() * take.num_frames());
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(state.iterations()) * take.num_frames(),
                                                  benchmark::Counter::kIsRate);
}
BENCHMARK(BM_NeuralMarkers)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
