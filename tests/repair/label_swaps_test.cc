// The path test for label swaps (find_path_swaps) and its use by the repair.
#include <cmath>
#include <numbers>
#include <numeric>

#include <gtest/gtest.h>

#include "kinrepair/calibrate/auto_subject.h"
#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/core/label_swaps.h"
#include "kinrepair/repair/repair.h"
#include "test_support.h"

namespace kinrepair {
namespace {

// Two markers 6 cm apart on a foot swinging forward at 1 m/s with a vertical bob, 120 Hz, plus a
// third marker 8 mm from the first.
MarkerTake two_markers_walking(int frames) {
  MarkerTake take(frames, 3);
  take.labels = {"MT1", "MT5", "NEAR"};
  take.rate = 120;
  for (int f = 0; f < frames; ++f) {
    const double t = f / 120.0;
    const Eigen::Vector3d foot(1.0 * t, 0.0, 0.05 + 0.04 * std::sin(2 * std::numbers::pi * t));
    take.set(f, 0, foot + Eigen::Vector3d(0, 0.03, 0));
    take.set(f, 1, foot + Eigen::Vector3d(0, -0.03, 0));
    take.set(f, 2, foot + Eigen::Vector3d(0.008, 0.03, 0));
  }
  return take;
}

std::vector<int> all_columns(const MarkerTake& take) {
  std::vector<int> c(static_cast<std::size_t>(take.num_markers()));
  std::iota(c.begin(), c.end(), 0);
  return c;
}

TEST(PathSwaps, ASwappedSpanIsFoundExactly) {
  MarkerTake take = two_markers_walking(300);
  for (int f = 40; f <= 89; ++f) std::swap(take.position(f, 0), take.position(f, 1));
  const auto spans = find_path_swaps(take, all_columns(take), take.rate);
  ASSERT_EQ(spans.size(), 1u);
  EXPECT_EQ(spans[0].a, 0);
  EXPECT_EQ(spans[0].b, 1);
  EXPECT_EQ(spans[0].first, 40);
  EXPECT_EQ(spans[0].last, 89);
  // A gap of one of them inside the span does not hide it; columns not asked about are not tried.
  for (int f = 60; f <= 70; ++f) take.set_valid(f, 1, false);
  EXPECT_EQ(find_path_swaps(take, all_columns(take), take.rate).size(), 1u);
  EXPECT_TRUE(find_path_swaps(take, {0, 2}, take.rate).empty());
}

TEST(PathSwaps, ATradeWithoutATradeBackOrTooLateIsNotUsed) {
  MarkerTake take = two_markers_walking(600);
  for (int f = 40; f < 600; ++f) std::swap(take.position(f, 0), take.position(f, 1));  // to the end
  EXPECT_TRUE(find_path_swaps(take, all_columns(take), take.rate).empty());
  take = two_markers_walking(600);
  for (int f = 40; f <= 400; ++f) std::swap(take.position(f, 0), take.position(f, 1));  // 3 s > 2 s
  EXPECT_TRUE(find_path_swaps(take, all_columns(take), take.rate).empty());
  PathSwapOptions longer;
  longer.max_span_s = 4.0;
  EXPECT_EQ(find_path_swaps(take, all_columns(take), take.rate, longer).size(), 1u);
}

TEST(PathSwaps, MarkersCloserThanTheJumpBarAreNeverTraded) {
  // MT1 and NEAR are 8 mm apart: trading them moves the two by 1.6 cm in all, under the 2 cm bar.
  MarkerTake take = two_markers_walking(300);
  for (int f = 40; f <= 89; ++f) std::swap(take.position(f, 0), take.position(f, 2));
  EXPECT_TRUE(find_path_swaps(take, all_columns(take), take.rate).empty());
  // Noise of 1 mm on every sample of a clean take: nothing.
  MarkerTake noisy = two_markers_walking(300);
  std::uint32_t state = 1;
  for (auto& p : noisy.positions())
    for (int i = 0; i < 3; ++i) {
      state = state * 1664525u + 1013904223u;
      p[i] += 0.001 * (static_cast<double>(state) / 4294967296.0 - 0.5);
    }
  EXPECT_TRUE(find_path_swaps(noisy, all_columns(noisy), noisy.rate).empty());
}

TEST(PathSwapsReal, CleanTakesHaveNoneAndCorruptedSwapsAreFoundWhereTheyAre) {
  KINREPAIR_REQUIRE_DATA();
  for (const char* path : {"takes/cmu-135_02/135_02.c3d", "c3d/c3dorg-sample26/Walking_Hybrid_1_1.c3d",
                           "c3d/c3dorg-sample26/Walking_Hybrid_1_3.c3d"}) {
    const MarkerTake clean = read_marker_take(testing::data_file(path), TakePoints::kMarkers);
    EXPECT_TRUE(find_path_swaps(clean, all_columns(clean), clean.rate).empty()) << path;
    // Every span found in a corruption with swaps is one of its swaps (same pair, frames within one of
    // the truth's), and most of its swaps are found.
    const Corruption broken = corrupt_take(clean, CorruptionProfile::named("swaps"), 1);
    const auto spans = find_path_swaps(broken.take, all_columns(broken.take), broken.take.rate);
    int swaps = 0, found = 0;
    for (const auto& iv : broken.intervals) {
      if (iv.kind != CorruptionKind::kSwap || iv.marker > iv.partner) continue;
      ++swaps;
      for (const auto& s : spans)
        found += s.a == iv.marker && s.b == iv.partner && std::abs(s.first - iv.first) <= 1 && std::abs(s.last - iv.last) <= 1;
    }
    for (const auto& s : spans) {
      bool known = false;
      for (const auto& iv : broken.intervals)
        known = known || (iv.kind == CorruptionKind::kSwap && iv.marker == s.a && iv.partner == s.b &&
                          s.first >= iv.first - 1 && s.last <= iv.last + 1);
      EXPECT_TRUE(known) << path << ": span " << broken.take.labels[s.a] << "/" << broken.take.labels[s.b] << " "
                         << s.first << "-" << s.last << " is no swap of the corruption";
    }
    ASSERT_GT(swaps, 0) << path;
    EXPECT_GE(found, swaps * 6 / 10) << path << ": " << found << " of " << swaps << " swaps found";
  }
}

TEST(PathSwapsReal, TheRepairGivesBackASwapOfTwoMarkersOfOneFoot) {
  // Walking_Hybrid_1_3's left first and fifth metatarsal markers traded for 209 frames: with the heel they
  // form a near-isosceles triangle, so the foot's rigid shape fits either labelling and only one of them
  // is found far from the reference. The path test finds the trades; both samples go back exactly.
  KINREPAIR_REQUIRE_DATA();
  const MarkerTake clean =
      read_marker_take(testing::data_file("c3d/c3dorg-sample26/Walking_Hybrid_1_3.c3d"), TakePoints::kMarkers);
  const int mt1 = clean.find_marker("L_MT_1"), mt5 = clean.find_marker("L_MT_5");
  ASSERT_GE(mt1, 0);
  ASSERT_GE(mt5, 0);
  MarkerTake broken = clean;
  int both_seen = 0;
  for (int f = 50; f <= 258; ++f) {
    std::swap(broken.position(f, mt1), broken.position(f, mt5));
    const bool v1 = broken.valid(f, mt1), v5 = broken.valid(f, mt5);
    broken.set_valid(f, mt1, v5);
    broken.set_valid(f, mt5, v1);
    both_seen += v1 && v5;
  }
  ASSERT_GT(both_seen, 150);
  const Subject subject = build_auto_subject(clean).subject;
  RepairOptions opt;
  opt.run.num_threads = 2;
  opt.final_solve = false;
  const RepairResult r = repair_take(subject, broken, opt);
  int exact = 0;
  for (int f = 50; f <= 258; ++f)
    if (clean.valid(f, mt1) && clean.valid(f, mt5))
      exact += (r.repaired.position(f, mt1) - clean.position(f, mt1)).norm() < 1e-9 &&
               (r.repaired.position(f, mt5) - clean.position(f, mt5)).norm() < 1e-9;
  EXPECT_GE(exact, both_seen * 9 / 10) << exact << " of " << both_seen;
  // Without the path test the swap is not given back: the fills are close, but not the input's samples.
  opt.detect.path_swap_min_far_fraction = 2.0;
  const RepairResult off = repair_take(subject, broken, opt);
  int exact_off = 0;
  for (int f = 50; f <= 258; ++f)
    if (clean.valid(f, mt1) && clean.valid(f, mt5))
      exact_off += (off.repaired.position(f, mt1) - clean.position(f, mt1)).norm() < 1e-9;
  EXPECT_LT(exact_off, both_seen / 4);
}

}  // namespace
}  // namespace kinrepair
