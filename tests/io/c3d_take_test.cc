// C3dFile <-> MarkerTake: metres, gap rules, filling back, new files from takes.
#include <cmath>

#include <gtest/gtest.h>

#include "kinrepair/io/c3d.h"
#include "test_support.h"

namespace kinrepair::c3d {
namespace {

using kinrepair::testing::data_file;

long invalid_samples(const MarkerTake& t) {
  long n = 0;
  for (auto v : t.valid_mask()) n += v ? 0 : 1;
  return n;
}

TEST(C3dTake, CmuTakeInMetresWithResidualGaps) {
  KINREPAIR_REQUIRE_DATA();
  const C3dFile f = read(data_file("takes/cmu-01_01/01_01.c3d"));
  Diagnostics diag;
  const MarkerTake t = to_marker_take(f, {}, &diag);
  // SOURCES.md: 42 points, frames 40-2790, 120 Hz, mm; ezc3d: 2773 invalid samples.
  EXPECT_EQ(t.num_markers(), 42);
  EXPECT_EQ(t.num_frames(), 2751);
  EXPECT_EQ(t.first_frame, 40);
  EXPECT_DOUBLE_EQ(t.rate, 120.0);
  EXPECT_EQ(t.source_units, "mm");
  EXPECT_EQ(t.gap_rule, "residual < 0");
  EXPECT_EQ(invalid_samples(t), 2773);
  EXPECT_EQ(t.labels, f.point_labels());
  // Positions are the file's millimetres / 1000.
  for (int fr : {0, 1000, 2750}) {
    for (int m = 0; m < t.num_markers(); ++m) {
      if (!t.valid(fr, m)) continue;
      for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(t.position(fr, m)[k], f.points.position(fr, m)[k] * 1e-3);
    }
  }
}

TEST(C3dTake, ZeroCodedGapsAreDetected) {
  KINREPAIR_REQUIRE_DATA();
  // FunctionalStatic: ezc3d counts 20960 all-zero samples and no residual gaps.
  const C3dFile f = read(data_file("c3d/btk/others/FunctionalStatic.c3d"));
  EXPECT_EQ(count_zero_samples(f), 20960u);
  const MarkerTake t = to_marker_take(f);
  EXPECT_EQ(invalid_samples(t), 20960);
  EXPECT_NE(t.gap_rule.find("X=Y=Z=0"), std::string::npos) << t.gap_rule;
  // Forced off, only the residual marks gaps.
  const MarkerTake raw = to_marker_take(f, TakeOptions{ZeroGaps::kValid});
  EXPECT_EQ(invalid_samples(raw), 0);
  EXPECT_NE(raw.gap_rule.find("kept as valid"), std::string::npos);
  // Qualisys files of sample26: zero-coded gaps (ezc3d: 818 zero samples).
  const C3dFile q = read(data_file("c3d/c3dorg-sample26/Capture0002.c3d"));
  EXPECT_EQ(invalid_samples(to_marker_take(q)), 818);
  // A file without zero samples is not affected by the rule.
  const C3dFile c = read(data_file("takes/cmu-135_02/135_02.c3d"));
  EXPECT_EQ(count_zero_samples(c), 0u);
  EXPECT_EQ(to_marker_take(c).gap_rule, "residual < 0");
}

TEST(C3dTake, UnnamedPointsGetGeneratedLabels) {
  KINREPAIR_REQUIRE_DATA();
  const C3dFile f = read(data_file("c3d/btk/c3d.org/sample24/MotionMonitorC3D.c3d"));
  const MarkerTake t = to_marker_take(f);
  ASSERT_EQ(t.num_markers(), 8);
  EXPECT_EQ(t.labels[0], "P1");
  EXPECT_EQ(t.labels[1], "M1");
  EXPECT_EQ(t.source_units, "m");
  EXPECT_DOUBLE_EQ(t.position(0, 1)[0], f.points.position(0, 1)[0]);
}

// Fills every gap of every marker with a straight line between its neighbours (or holds the
// nearest value at the ends); returns the number of filled samples.
long fill_linear(MarkerTake& t) {
  long filled = 0;
  for (int m = 0; m < t.num_markers(); ++m) {
    for (const Gap& g : find_gaps(t, m)) {
      const int before = g.first - 1, after = g.last + 1;
      const bool has_before = before >= 0, has_after = after < t.num_frames();
      if (!has_before && !has_after) continue;
      for (int f = g.first; f <= g.last; ++f) {
        Eigen::Vector3d p;
        if (has_before && has_after) {
          const double s = static_cast<double>(f - before) / (after - before);
          p = (1 - s) * t.position(before, m) + s * t.position(after, m);
        } else {
          p = has_before ? t.position(before, m) : t.position(after, m);
        }
        t.set(f, m, p);
        ++filled;
      }
    }
  }
  return filled;
}

TEST(C3dTake, ReplacePointsMarksFilledSamplesAndKeepsTheRest) {
  KINREPAIR_REQUIRE_DATA();
  const C3dFile original = read(data_file("takes/cmu-01_01/01_01.c3d"));
  MarkerTake take = to_marker_take(original);
  const MarkerTake before = take;
  const long filled = fill_linear(take);
  ASSERT_GT(filled, 1000);
  // Also drop one sample that was valid.
  ASSERT_TRUE(take.valid(10, 0));
  take.set_valid(10, 0, false);

  C3dFile repaired = original;
  replace_points(repaired, take);
  const C3dFile back = parse(serialize(repaired), "repaired.c3d");
  const MarkerTake again = to_marker_take(back);
  ASSERT_EQ(again.num_frames(), take.num_frames());
  long residual_zero = 0;
  for (int f = 0; f < take.num_frames(); ++f) {
    for (int m = 0; m < take.num_markers(); ++m) {
      ASSERT_EQ(again.valid(f, m), take.valid(f, m)) << f << " " << m;
      if (!take.valid(f, m)) continue;
      // Metres -> mm float -> metres: float precision of the mm value.
      EXPECT_NEAR((again.position(f, m) - take.position(f, m)).norm(), 0.0, 1e-7);
      const std::size_t i = back.points.index(f, m);
      if (before.valid(f, m)) {
        EXPECT_EQ(back.points.residual[i], original.points.residual[i]);
        EXPECT_EQ(back.points.cameras[i], original.points.cameras[i]);
      } else {
        // Filled by us: residual 0 (interpolated) and no cameras.
        EXPECT_EQ(back.points.residual[i], 0.0f);
        EXPECT_EQ(back.points.cameras[i], 0);
        ++residual_zero;
      }
    }
  }
  EXPECT_EQ(residual_zero, filled);
  EXPECT_FALSE(back.points.valid(10, 0));
  // Analog, parameters and events untouched.
  EXPECT_EQ(back.groups.size(), original.groups.size());
  EXPECT_EQ(back.point_labels(), original.point_labels());
}

TEST(C3dTake, ReplacePointsFillsZeroCodedGaps) {
  KINREPAIR_REQUIRE_DATA();
  C3dFile f = read(data_file("c3d/c3dorg-sample26/Capture0002.c3d"));
  MarkerTake take = to_marker_take(f);
  const long filled = fill_linear(take);
  ASSERT_GT(filled, 0);
  replace_points(f, take);
  // No zero-coded samples are left; the filled ones carry residual 0.
  EXPECT_EQ(count_zero_samples(f), 0u);
  EXPECT_EQ(invalid_samples(to_marker_take(f)), invalid_samples(take));
}

TEST(C3dTake, ReplacePointsRejectsAnotherTake) {
  KINREPAIR_REQUIRE_DATA();
  C3dFile f = read(data_file("c3d/btk/others/MyCube.c3d"));
  MarkerTake t = to_marker_take(f);
  t.labels[0] = "NOT_THERE";
  EXPECT_THROW(replace_points(f, t), Error);
  MarkerTake wrong(2, f.points.points);
  EXPECT_THROW(replace_points(f, wrong), Error);
}

TEST(C3dTake, FromMarkerTakeMakesAValidMinimalFile) {
  // 300 markers (LABELS + LABELS2), gaps, 250 Hz, starting at frame 17, in metres.
  const int frames = 50, markers = 300;
  MarkerTake t(frames, markers);
  t.rate = 250.0;
  t.first_frame = 17;
  t.source_units = "m";
  t.labels.assign(markers, "");
  for (int m = 0; m < markers; ++m) t.labels[m] = "subject:M" + std::to_string(m);
  for (int f = 0; f < frames; ++f) {
    for (int m = 0; m < markers; ++m) {
      if ((f + m) % 11 == 0) continue;
      t.set(f, m, Eigen::Vector3d(0.001 * m, -0.5 + 0.01 * f, 1.25));
    }
  }
  const C3dFile c = from_marker_take(t);
  Diagnostics diag;
  const C3dFile b = parse(serialize(c), "new.c3d", &diag);
  EXPECT_TRUE(diag.empty()) << diag.warnings.front().message;
  for (const char* name :
       {"USED", "SCALE", "RATE", "DATA_START", "FRAMES", "LABELS", "LABELS2", "DESCRIPTIONS", "UNITS"}) {
    EXPECT_TRUE(b.find("POINT", name)) << name;
  }
  EXPECT_EQ(b.find("POINT", "LABELS")->string_count(), 255u);
  EXPECT_EQ(b.find("ANALOG", "USED")->as_int(), 0);
  EXPECT_EQ(b.point_units, "m");
  const MarkerTake r = to_marker_take(b);
  EXPECT_EQ(r.labels, t.labels);
  EXPECT_EQ(r.first_frame, 17);
  EXPECT_DOUBLE_EQ(r.rate, 250.0);
  EXPECT_EQ(r.gap_rule, "residual < 0");
  for (int f = 0; f < frames; ++f) {
    for (int m = 0; m < markers; ++m) {
      ASSERT_EQ(r.valid(f, m), t.valid(f, m));
      if (t.valid(f, m)) EXPECT_NEAR((r.position(f, m) - t.position(f, m)).norm(), 0.0, 1e-7);
    }
  }
}

TEST(C3dTake, FromMarkerTakeConvertsUnknownUnitsToMillimetres) {
  MarkerTake t(3, 1);
  t.labels = {"A"};
  t.rate = 100;
  t.source_units = "in";  // not a C3D unit: written as mm
  t.set(0, 0, Eigen::Vector3d(1.0, 2.0, 3.0));
  const C3dFile b = parse(serialize(from_marker_take(t)), "in.c3d");
  EXPECT_EQ(b.point_units, "mm");
  EXPECT_FLOAT_EQ(b.points.position(0, 0)[2], 3000.0f);
  EXPECT_FALSE(b.points.valid(1, 0));
  const MarkerTake r = to_marker_take(b);
  EXPECT_NEAR(r.position(0, 0).y(), 2.0, 1e-6);
}

}  // namespace
}  // namespace kinrepair::c3d
