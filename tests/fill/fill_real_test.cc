// Marker-level fills on real takes: known valid stretches removed, filled, compared with what was removed.
//
// CMU 135_02 (41 markers, 5202 frames at 120 Hz, no gaps) is the truth. The accuracy table of
// docs/fill.md is printed by FillSlow.AccuracyOnRemovedStretchesOf135_02.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>

#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/fill/fill.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using testing::data_file;

const MarkerTake& take_135_02() {
  static const MarkerTake take = read_marker_take(data_file("takes/cmu-135_02/135_02.c3d"));
  return take;
}

int marker(const MarkerTake& t, const char* label) {
  const int m = t.find_marker(label);
  EXPECT_GE(m, 0) << label;
  return m;
}

struct Errors {
  double mean = 0, max = 0;
  int samples = 0, unfilled = 0;
  std::vector<double> all;
  void add(double e) {
    all.push_back(e);
    mean += e;
    max = std::max(max, e);
    ++samples;
  }
  void finish() {
    if (samples) mean /= samples;
  }
  double percentile(double p) {
    if (all.empty()) return 0;
    std::sort(all.begin(), all.end());
    return all[std::min(all.size() - 1, static_cast<std::size_t>(p * all.size()))];
  }
};

// Removes [first, first + length) of `m` at each start, fills, accumulates the error against the truth.
void remove_fill_compare(const MarkerTake& truth, int m, const std::vector<int>& starts, int length, FillMethod method,
                         const FillOptions& options, Errors& errors) {
  MarkerTake t = truth;
  for (int s : starts)
    for (int f = s; f < s + length; ++f) t.set_valid(f, m, false);
  fill_gaps(t, method, options);
  for (int s : starts)
    for (int f = s; f < s + length; ++f) {
      if (!t.valid(f, m)) {
        ++errors.unfilled;
        continue;
      }
      errors.add((t.position(f, m) - truth.position(f, m)).norm());
    }
}

TEST(FillReal, LinearOnATenthOfASecondOfASlowMarkerIsWithinMillimetres) {
  KINREPAIR_REQUIRE_DATA();
  const MarkerTake& truth = take_135_02();
  // Back-of-pelvis marker: moves with the trunk, the slowest part of a walk.
  Errors e;
  const int m = marker(truth, "LBWT");
  remove_fill_compare(truth, m, {300, 1200, 2100, 3000, 3900}, 12, FillMethod::kLinear, {}, e);
  e.finish();
  EXPECT_EQ(e.unfilled, 0);
  // Measured 4.6 mm mean, 19 mm max (135_02 is a martial-arts walk: the pelvis moves at up to ~1 m/s).
  EXPECT_LT(e.mean, 0.006) << e.mean;
  EXPECT_LT(e.max, 0.025) << e.max;
}

TEST(FillReal, RigidFillsAHeadMarkerFromTheOtherThreeWithinACentimetre) {
  KINREPAIR_REQUIRE_DATA();
  const MarkerTake& truth = take_135_02();
  FillOptions o;
  o.donors = {marker(truth, "RFHD"), marker(truth, "LBHD"), marker(truth, "RBHD")};
  Errors e;
  remove_fill_compare(truth, marker(truth, "LFHD"), {300, 1200, 2100, 3000, 3900}, 60, FillMethod::kRigid, o, e);
  e.finish();
  EXPECT_EQ(e.unfilled, 0);
  EXPECT_LT(e.mean, 0.005) << e.mean;
  EXPECT_LT(e.max, 0.01) << e.max;
}

// One marker at a time, five removed stretches of each length per marker, every method.
TEST(FillSlow, AccuracyOnRemovedStretchesOf135_02) {
  KINREPAIR_REQUIRE_DATA();
  const MarkerTake& truth = take_135_02();
  const std::vector<int> starts = {300, 1200, 2100, 3000, 3900};
  std::printf("method      gap      mean mm   p95 mm   max mm  unfilled\n");
  for (FillMethod method : all_fill_methods()) {
    for (int length : {12, 60, 240}) {
      Errors e;
      for (int m = 0; m < truth.num_markers(); ++m) remove_fill_compare(truth, m, starts, length, method, {}, e);
      e.finish();
      std::printf("%-10s %5.2f s %9.1f %8.1f %8.1f %9d\n", std::string(fill_method_name(method)).c_str(),
                  length / truth.rate, 1e3 * e.mean, 1e3 * e.percentile(0.95), 1e3 * e.max, e.unfilled);
    }
  }
}

// Every marker with a 0.1 s, a 0.5 s and a 2 s gap at staggered places: the time of one whole-take fill.
TEST(FillSlow, WholeTakeFillTime) {
  KINREPAIR_REQUIRE_DATA();
  const MarkerTake& truth = take_135_02();
  MarkerTake broken = truth;
  for (int m = 0; m < truth.num_markers(); ++m) {
    const int base = 100 + 37 * m;  // the last gap ends by frame 4820 of 5202
    for (auto [offset, length] : {std::pair{0, 12}, std::pair{1500, 60}, std::pair{3000, 240}})
      for (int f = base + offset; f < base + offset + length; ++f) broken.set_valid(f, m, false);
  }
  for (FillMethod method : all_fill_methods()) {
    MarkerTake t = broken;
    const auto start = std::chrono::steady_clock::now();
    const FillReport r = fill_gaps(t, method);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("%-10s %d x %d: %.3f s, %d samples filled, %d left\n", std::string(fill_method_name(method)).c_str(),
                truth.num_frames(), truth.num_markers(), seconds, r.filled_samples, r.unfilled_samples);
    std::map<std::string, int> why;
    for (const auto& g : r.gaps)
      if (!g.filled) ++why[g.why_not];
    for (const auto& [text, count] : why) std::printf("  %d gaps: %s\n", count, text.c_str());
    EXPECT_LT(seconds, 2.0) << fill_method_name(method);
  }
}

}  // namespace
}  // namespace kinrepair
