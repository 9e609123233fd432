// Invented data (repair/invented.h): filled samples with no observation of the marker within the
// window, or in frames with too few markers seen, counted per marker.
#include <gtest/gtest.h>

#include "kinrepair/repair/invented.h"

namespace kinrepair {
namespace {

// n frames x m markers at `rate`, every sample valid.
MarkerTake seen_take(int n, int m, double rate) {
  MarkerTake t(n, m);
  t.rate = rate;
  for (int f = 0; f < n; ++f)
    for (int c = 0; c < m; ++c) t.set_valid(f, c, true);
  for (int c = 0; c < m; ++c) t.labels[static_cast<std::size_t>(c)] = "M" + std::to_string(c);
  return t;
}

TEST(Invented, ANeverSeenMarkerIsInventedWholeAShortGapIsNot) {
  // Five markers, so that the frames of the short gap still have three others in view.
  MarkerTake t = seen_take(300, 5, 100.0);
  std::vector<std::uint8_t> changed(300 * 5, 0);
  for (int f = 0; f < 300; ++f) {
    t.set_valid(f, 2, false);  // marker 2 never seen, filled throughout
    changed[f * 5 + 2] = 1;
  }
  for (int f = 100; f < 150; ++f) {  // a 0.5 s gap of marker 0: held by its borders
    t.set_valid(f, 0, false);
    changed[f * 5 + 0] = 1;
  }
  const InventedSummary s = find_invented(t, changed);
  ASSERT_EQ(s.markers.size(), 1u);
  EXPECT_EQ(s.markers[0].column, 2);
  EXPECT_EQ(s.markers[0].frames, 300);
  EXPECT_DOUBLE_EQ(s.markers[0].fraction, 1.0);
  EXPECT_EQ(s.samples, 300u);
  EXPECT_EQ(s.worst_column, 2);
}

TEST(Invented, ALongGapCountsBeyondTheWindowAndBareFramesCountForEveryMarker) {
  MarkerTake t = seen_take(1000, 4, 100.0);
  std::vector<std::uint8_t> changed(1000 * 4, 0);
  // Marker 1 missing for frames 100..599 (5 s): samples more than 100 frames (1 s) from frame 99
  // and from frame 600 are 200..499, 300 of them.
  for (int f = 100; f < 600; ++f) t.set_valid(f, 1, false), changed[f * 4 + 1] = 1;
  // Frames 800..819: two of four markers seen (under 3), markers 2 and 3 filled there.
  for (int f = 800; f < 820; ++f)
    for (int c : {2, 3}) t.set_valid(f, c, false), changed[f * 4 + c] = 1;
  const InventedSummary s = find_invented(t, changed);
  ASSERT_EQ(s.markers.size(), 3u);
  EXPECT_EQ(s.markers[0].column, 1);
  EXPECT_EQ(s.markers[0].frames, 300);
  EXPECT_EQ(s.markers[1].frames, 20);
  EXPECT_EQ(s.markers[2].frames, 20);
  EXPECT_EQ(s.samples, 340u);
  EXPECT_DOUBLE_EQ(s.max_fraction, 0.3);
  // A wider window holds the long gap; a lower bar for the frame holds the bare frames.
  InventedOptions o;
  o.window_s = 3.0;
  o.min_frame_markers = 2;
  EXPECT_EQ(find_invented(t, changed, o).samples, 0u);
}

TEST(Invented, NothingChangedNothingInvented) {
  const MarkerTake t = seen_take(10, 2, 120.0);
  const InventedSummary s = find_invented(t, std::vector<std::uint8_t>(20, 0));
  EXPECT_TRUE(s.markers.empty());
  EXPECT_EQ(s.worst_column, -1);
  EXPECT_EQ(s.max_fraction, 0.0);
}

}  // namespace
}  // namespace kinrepair
