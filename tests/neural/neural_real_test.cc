// The shipped neural model on a real take (CMU 135_02, the benchmark take, never trained on): the
// reference's rebuilt markers against the clean take, clean and with Holden's corruption.
// Skips without the data or the model. Prints the figures docs/neural.md quotes.
#include <cstdio>

#include <gtest/gtest.h>

#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/neural/neural_reference.h"
#include "test_support.h"

namespace kinrepair {
namespace {

double mean_distance(const MarkerTake& rebuilt, const MarkerTake& clean, const MarkerMatch& match, int frames) {
  double sum = 0.0;
  int n = 0;
  for (int f = 0; f < frames; ++f)
    for (int k = 0; k < rebuilt.num_markers(); ++k) {
      const int col = match.take_column[k];
      if (col < 0 || !clean.valid(f, col)) continue;
      sum += (rebuilt.position(f, k) - clean.position(f, col)).norm();
      ++n;
    }
  return sum / std::max(1, n);
}

TEST(NeuralRealSlow, Take135CleanAndHolden) {
  if (!testing::have_data()) GTEST_SKIP() << "no data";
  if (!std::filesystem::exists(default_model_path("cmu41"))) GTEST_SKIP() << "no shipped model";
  MarkerTake full = read_marker_take(testing::data_file("takes/cmu-135_02/135_02.c3d"));
  // The first 1200 frames (10 s) keep the test short.
  const int frames = std::min(1200, full.num_frames());
  MarkerTake clean(frames, full.num_markers());
  clean.labels = full.labels;
  clean.rate = full.rate;
  for (int f = 0; f < frames; ++f)
    for (int k = 0; k < full.num_markers(); ++k)
      if (full.valid(f, k)) clean.set(f, k, full.position(f, k));
  const Subject subject = load_template("cmu41");  // calibrated on this take's person
  const MarkerMatch match = match_markers(subject.layout, clean);
  const NeuralReference ref = NeuralReference::with_default_model("cmu41");

  const JointTrajectory t = ref.solve(subject, clean, match, nullptr, {2, {}}).globals;
  const double clean_err = mean_distance(rebuild_markers(subject, t, clean.rate), clean, match, frames);

  const Corruption broken = corrupt_take(clean, CorruptionProfile::named("holden"), 1);
  const JointTrajectory tb = ref.solve(subject, broken.take, match, nullptr, {2, {}}).globals;
  const double holden_err = mean_distance(rebuild_markers(subject, tb, clean.rate), clean, match, frames);
  std::printf("neural reference on 135_02 (first %d frames): rebuilt markers vs the clean take %.2f cm (clean input), "
              "%.2f cm (holden corruption, seed 1)\n",
              frames, 100 * clean_err, 100 * holden_err);
  EXPECT_LT(clean_err, 0.08);
  EXPECT_LT(holden_err, 0.10);
}

}  // namespace
}  // namespace kinrepair
