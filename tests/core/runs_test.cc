// Runs of frames (core/runs.h) on masks whose runs are known by hand.
#include "kinrepair/core/runs.h"

#include <gtest/gtest.h>

#include <vector>

#include "kinrepair/core/marker_take.h"

namespace kinrepair {
namespace {

std::vector<FrameRun> runs_of(const std::vector<int>& mask) {
  return find_runs(static_cast<int>(mask.size()), [&](int f) { return mask[static_cast<std::size_t>(f)] != 0; });
}

TEST(Runs, FindsMaximalRunsInFrameOrder) {
  EXPECT_EQ(runs_of({0, 1, 1, 0, 1, 0}), (std::vector<FrameRun>{{1, 2}, {4, 4}}));
  EXPECT_EQ(runs_of({1, 1, 0, 0, 1, 1, 1}), (std::vector<FrameRun>{{0, 1}, {4, 6}}));  // touching both ends
  EXPECT_EQ(runs_of({1, 1, 1}), (std::vector<FrameRun>{{0, 2}}));
  EXPECT_EQ(runs_of({0, 0}), std::vector<FrameRun>{});
  EXPECT_EQ(runs_of({}), std::vector<FrameRun>{});
  EXPECT_EQ(runs_of({0, 1, 1, 0, 1, 0})[0].length(), 2);
}

TEST(Runs, CallsThePredicateOncePerFrameInOrder) {
  std::vector<int> calls;
  find_runs(4, [&](int f) {
    calls.push_back(f);
    return f != 2;
  });
  EXPECT_EQ(calls, (std::vector<int>{0, 1, 2, 3}));
}

TEST(Runs, EqualRunsCoverEveryFrame) {
  const std::vector<int> keys = {-1, 3, 3, 5, -1};
  const auto runs = find_equal_runs(5, [&](int f) { return keys[static_cast<std::size_t>(f)]; });
  ASSERT_EQ(runs.size(), 4u);
  EXPECT_EQ(runs[0].first, (FrameRun{0, 0}));
  EXPECT_EQ(runs[0].second, -1);
  EXPECT_EQ(runs[1].first, (FrameRun{1, 2}));
  EXPECT_EQ(runs[1].second, 3);
  EXPECT_EQ(runs[2].first, (FrameRun{3, 3}));
  EXPECT_EQ(runs[2].second, 5);
  EXPECT_EQ(runs[3].first, (FrameRun{4, 4}));
  EXPECT_TRUE(find_equal_runs(0, [](int) { return 0; }).empty());
}

TEST(Runs, GapsAreTheRunsOfInvalidFrames) {
  MarkerTake take(6, 2);  // every sample invalid until set
  for (int f = 0; f < 6; ++f) take.set_valid(f, 0, true), take.set_valid(f, 1, f != 0 && f != 3 && f != 4);
  EXPECT_EQ(find_gaps(take, 1), (std::vector<Gap>{{0, 0}, {3, 4}}));
  EXPECT_TRUE(find_gaps(take, 0).empty());
}

}  // namespace
}  // namespace kinrepair
