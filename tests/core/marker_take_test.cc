#include "kinrepair/core/marker_take.h"

#include <gtest/gtest.h>

#include "kinrepair/core/error.h"

namespace kinrepair {
namespace {

TEST(MarkerTake, FindsLabelsWithAndWithoutSubjectPrefix) {
  MarkerTake take(2, 3);
  take.labels = {"male:LFHD", "RFHD", "Other:LFHD"};
  EXPECT_EQ(take.find_marker("LFHD"), 0);       // first bare match
  EXPECT_EQ(take.find_marker("Other:LFHD"), 2);  // exact match wins
  EXPECT_EQ(take.find_marker("x:RFHD"), 1);
  EXPECT_EQ(take.find_marker("C7"), -1);
}

TEST(MarkerTake, LabelRanks) {
  EXPECT_EQ(label_match_rank("LFHD", "LFHD"), 3);
  EXPECT_EQ(label_match_rank("Male:LFHD", "LFHD"), 2);
  EXPECT_EQ(label_match_rank("LFHD", "Matt:LFHD"), 2);
  EXPECT_EQ(label_match_rank("r asis", "R_ASIS"), 1);
  EXPECT_EQ(label_match_rank("Male:R-ASIS", "rasis"), 1);
  EXPECT_EQ(label_match_rank("RASIS", "LASIS"), 0);
  EXPECT_EQ(label_match_rank("_", " "), 0);  // nothing left to compare
  EXPECT_EQ(normalise_label("Matt: R_A-S IS"), "rasis");
  EXPECT_EQ(subject_prefix("Matt:LFHD"), "Matt");
  EXPECT_EQ(subject_prefix("LFHD"), "");
}

TEST(MarkerTake, FindsLabelsAsPeopleWriteThem) {
  MarkerTake take(3, 4);
  take.labels = {"r asis", "RASIS", "Male:LFHD", "lfhd"};
  take.set(0, 0, Eigen::Vector3d::Zero());
  take.set(1, 0, Eigen::Vector3d::Zero());
  take.set(0, 3, Eigen::Vector3d::Zero());
  EXPECT_EQ(take.find_marker("R_ASIS"), 0);  // two normalised matches: the one with more samples
  EXPECT_EQ(take.find_marker("RASIS"), 1);   // exact
  EXPECT_EQ(take.find_marker("LFHD"), 2);    // prefix stripped beats normalised, whatever the samples
  EXPECT_EQ(take.find_marker("Lfhd"), 3);
  EXPECT_EQ(take.find_marker("RFHD"), -1);
}

TEST(MarkerTake, GapsAreRunsOfInvalidFrames) {
  MarkerTake take(10, 1);
  for (int f : {0, 1, 4, 5, 6, 8}) take.set(f, 0, Eigen::Vector3d(f, 0, 0));
  const auto gaps = find_gaps(take, 0);
  ASSERT_EQ(gaps.size(), 3u);
  EXPECT_EQ(gaps[0].first, 2);
  EXPECT_EQ(gaps[0].last, 3);
  EXPECT_EQ(gaps[1].first, 7);
  EXPECT_EQ(gaps[1].length(), 1);
  EXPECT_EQ(gaps[2].first, 9);
  EXPECT_EQ(gaps[2].last, 9);
  EXPECT_EQ(take.missing_frames(0), 4);
}

TEST(MarkerTake, UnitsConvertToMetres) {
  EXPECT_DOUBLE_EQ(metres_per_unit("mm"), 1e-3);
  EXPECT_DOUBLE_EQ(metres_per_unit("CM"), 1e-2);
  EXPECT_DOUBLE_EQ(metres_per_unit("m"), 1.0);
  EXPECT_DOUBLE_EQ(metres_per_unit("furlong"), 0.0);
}

TEST(FileError, MessageNamesFilePlaceAndProblem) {
  const FileError e("take.c3d", FileLocation::byte(512), "parameter section truncated");
  EXPECT_STREQ(e.what(), "take.c3d: byte 512: parameter section truncated");
  const FileError l("a.trc", FileLocation::line(7), "expected 3 numbers");
  EXPECT_STREQ(l.what(), "a.trc: line 7: expected 3 numbers");
}

}  // namespace
}  // namespace kinrepair
