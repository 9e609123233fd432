// Template choice (rank_templates) and per-take calibration with the Plug-in Gait and cluster
// templates on real takes.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "kinrepair/calibrate/from_markers.h"
#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/error.h"
#include "kinrepair/solve/solver.h"
#include "test_support.h"

namespace kinrepair {
namespace {

std::vector<std::string> labels_of(const std::string& name) {
  std::vector<std::string> out;
  for (const auto& m : load_template(name).layout.markers) out.push_back(m.label);
  return out;
}

// Template markers whose label is in `labels`, counted here without match_markers.
int shared_count(const std::string& name, const std::vector<std::string>& labels) {
  const std::set<std::string> have(labels.begin(), labels.end());
  int n = 0;
  for (const auto& l : labels_of(name)) n += have.count(l) ? 1 : 0;
  return n;
}

TEST(TemplateChoice, RanksByMarkersCoveredThenFraction) {
  // The lower-body Plug-in Gait markers without SACR, plus model outputs and an unlabelled point:
  // pig-lower and pig-full both cover 16, pig-lower is the larger fraction of its template.
  std::vector<std::string> labels;
  for (const auto& l : labels_of("pig-lower"))
    if (l != "SACR") labels.push_back(l);
  const std::vector<std::string> bare = labels;
  for (const char* extra : {"LHipAngles", "RKneeMoment", "CentreOfMass", "*1", "PELO"}) labels.push_back(extra);
  const auto fits = rank_templates(labels);
  ASSERT_EQ(fits.size(), 4u);
  EXPECT_EQ(fits[0].name, "pig-lower");
  EXPECT_EQ(fits[0].found, 16);
  EXPECT_EQ(fits[0].markers, 17);
  EXPECT_EQ(fits[1].name, "pig-full");
  EXPECT_EQ(fits[1].found, 16);
  EXPECT_EQ(fits[2].name, "cmu41");
  EXPECT_EQ(fits[2].found, shared_count("cmu41", labels));
  EXPECT_EQ(fits[3].name, "cluster-lower");
  EXPECT_EQ(fits[3].found, 0);
  // The extra labels change nothing.
  const auto bare_fits = rank_templates(bare);
  for (std::size_t k = 0; k < fits.size(); ++k) {
    EXPECT_EQ(bare_fits[k].name, fits[k].name);
    EXPECT_EQ(bare_fits[k].found, fits[k].found);
  }
}

TEST(TemplateChoice, PrefixedCmuLabelsChooseCmu41) {
  std::vector<std::string> labels;
  for (const auto& l : labels_of("cmu41")) labels.push_back("actor:" + l);
  const auto fits = rank_templates(labels);
  EXPECT_EQ(fits[0].name, "cmu41");
  EXPECT_EQ(fits[0].found, 41);
  EXPECT_EQ(fits[1].name, "pig-full");
  EXPECT_EQ(fits[1].found, shared_count("pig-full", labels_of("cmu41")));
  EXPECT_NEAR(fits[1].fraction(), fits[1].found / 40.0, 1e-12);
}

TEST(TemplateChoice, RealTakesChooseTheirMarkerSet) {
  KINREPAIR_REQUIRE_DATA();
  const struct {
    const char* take;
    const char* best;
    int found;
  } cases[] = {
      {"c3d/btk/PiG/PiG_Motion-FlatFoot-Full.c3d", "pig-full", 35},
      {"c3d/btk/PiG/PiG_Motion-FlatFoot-One.c3d", "pig-full", 35},
      {"c3d/btk/PiG/PiG_Calibration-FlatFoot-Full.c3d", "pig-full", 35},
      {"c3d/btk/PiG/PiG_Motion3_FF.c3d", "pig-lower", 16},
      {"c3d/btk/PiG/PiG_Motion3_noFF.c3d", "pig-lower", 16},
      {"takes/cmu-01_01/01_01.c3d", "cmu41", 41},
      {"takes/cmu-135_02/135_02.c3d", "cmu41", 41},
      {"c3d/c3dorg-sample26/Walking_Hybrid_1_1.c3d", "cluster-lower", 25},
  };
  for (const auto& c : cases) {
    const MarkerTake take = read_marker_take(testing::data_file(c.take));
    const auto fits = rank_templates(take);
    ASSERT_FALSE(fits.empty());
    EXPECT_EQ(fits[0].name, c.best) << c.take;
    EXPECT_EQ(fits[0].found, c.found) << c.take;
  }
}

// Solve RMS of a take with a subject calibrated from it (every layout marker the take has).
double solve_rms(const MarkerTake& take, const Subject& subject) {
  SolveOptions so;
  so.allow_missing_markers = true;
  so.num_threads = 2;
  return solve_take(subject, take, so).summary.marker_rms;
}

TEST(TemplateChoiceSlow, PigFullCalibratesAndSolvesThePlugInGaitTake) {
  KINREPAIR_REQUIRE_DATA();
  const MarkerTake take = read_marker_take(testing::data_file("c3d/btk/PiG/PiG_Motion-FlatFoot-Full.c3d"));
  MarkerCalibrateOptions co;
  co.solve.num_threads = 2;
  const TemplateCalibration pig = calibrate_from_markers(take, load_template("pig-full"), co);
  // Every Plug-in Gait marker of the take is in the subject; only the optional arm markers and SACR
  // (the take has the PSIS pair) are missing.
  EXPECT_EQ(pig.report.matched, 35);
  EXPECT_EQ(std::set<std::string>(pig.report.missing.begin(), pig.report.missing.end()),
            (std::set<std::string>{"LUPA", "LFRM", "RUPA", "RFRM", "SACR"}));
  const double rms_pig = solve_rms(take, pig.subject);
  EXPECT_LT(rms_pig, 0.0055) << "measured 4.94 mm";  // docs/calibration.md
  // cmu41 leaves 7 of the take's markers out (LASI, RASI, LPSI, RPSI, LTIB, RTIB, RBAK): they would
  // be neither solved nor repaired.
  const TemplateCalibration cmu = calibrate_from_markers(take, load_template("cmu41"), co);
  EXPECT_EQ(cmu.report.matched, 28);
  EXPECT_EQ(pig.report.matched - cmu.report.matched, 7);
  // cmu41 fits its 28 a little tighter (4.15 mm, docs/calibration.md); pig-full must stay close.
  EXPECT_LT(rms_pig, solve_rms(take, cmu.subject) + 0.0015);
}

// The take with its PSIS pair replaced by one SACR marker midway between them (valid where both are).
MarkerTake with_sacrum_instead_of_psis(const MarkerTake& take) {
  int l = -1, r = -1;
  for (int m = 0; m < take.num_markers(); ++m) {
    if (take.labels[m] == "LPSI") l = m;
    if (take.labels[m] == "RPSI") r = m;
  }
  EXPECT_GE(l, 0);
  EXPECT_GE(r, 0);
  MarkerTake out(take.num_frames(), take.num_markers() + 1);
  out.rate = take.rate;
  out.labels = take.labels;
  out.labels[l] = "xLPSI_hidden";
  out.labels[r] = "xRPSI_hidden";
  out.labels.push_back("SACR");
  const int s = take.num_markers();
  for (int f = 0; f < take.num_frames(); ++f) {
    for (int m = 0; m < take.num_markers(); ++m) {
      out.position(f, m) = take.position(f, m);
      out.set_valid(f, m, take.valid(f, m));
    }
    out.position(f, s) = 0.5 * (take.position(f, l) + take.position(f, r));
    out.set_valid(f, s, take.valid(f, l) && take.valid(f, r));
  }
  return out;
}

TEST(TemplateChoiceSlow, PigFullTakesSacrumInsteadOfThePsisPair) {
  KINREPAIR_REQUIRE_DATA();
  const MarkerTake take =
      with_sacrum_instead_of_psis(read_marker_take(testing::data_file("c3d/btk/PiG/PiG_Motion-FlatFoot-Full.c3d")));
  const auto fits = rank_templates(take);
  EXPECT_EQ(fits[0].name, "pig-full");
  EXPECT_EQ(fits[0].found, 34);
  MarkerCalibrateOptions co;
  co.solve.num_threads = 2;
  const TemplateCalibration pig = calibrate_from_markers(take, load_template("pig-full"), co);
  EXPECT_EQ(pig.report.matched, 34);
  EXPECT_NE(std::find(pig.report.missing.begin(), pig.report.missing.end(), "LPSI"), pig.report.missing.end());
  // One pelvis marker fewer than with the pair (4.94 mm): measured 5.90 mm.
  EXPECT_LT(solve_rms(take, pig.subject), 0.0065);
}

TEST(TemplateChoice, PigLowerCalibratesTheLowerBodyTake) {
  KINREPAIR_REQUIRE_DATA();
  const MarkerTake take = read_marker_take(testing::data_file("c3d/btk/PiG/PiG_Motion3_FF.c3d"));
  MarkerCalibrateOptions co;
  co.solve.num_threads = 2;
  const TemplateCalibration pig = calibrate_from_markers(take, load_template("pig-lower"), co);
  EXPECT_EQ(pig.report.matched, 16);
  EXPECT_LT(solve_rms(take, pig.subject), 0.0075) << "measured 6.83 mm";
  // Neither the CMU set (10 of 41 labels) nor the full-body set (16 of 40) has enough of its markers.
  EXPECT_THROW(calibrate_from_markers(take, load_template("cmu41"), co), Error);
  EXPECT_THROW(calibrate_from_markers(take, load_template("pig-full"), co), Error);
}

TEST(TemplateChoice, ClusterLowerCalibratesTheQualisysHybridTake) {
  KINREPAIR_REQUIRE_DATA();
  const MarkerTake take = read_marker_take(testing::data_file("c3d/c3dorg-sample26/Walking_Hybrid_1_1.c3d"));
  MarkerCalibrateOptions co;
  co.solve.num_threads = 2;
  const TemplateCalibration cal = calibrate_from_markers(take, load_template("cluster-lower"), co);
  EXPECT_EQ(cal.report.matched, 25);
  EXPECT_LT(cal.report.rms, 0.0075) << "measured 6.27 mm";
}

TEST(TemplateChoiceSlow, RepairPicksTheTemplateOfTheTake) {
  KINREPAIR_REQUIRE_DATA();
  testing::TempDir dir;
  for (const auto& [take, name] : {std::pair{"c3d/btk/PiG/PiG_Motion-FlatFoot-Full.c3d", "pig-full"},
                                   std::pair{"c3d/btk/PiG/PiG_Motion3_FF.c3d", "pig-lower"}}) {
    const auto r = testing::run_cli("repair " + testing::quoted(testing::data_file(take)) + " -o " +
                                    testing::quoted(dir / "out.c3d") + " --threads 2");
    ASSERT_EQ(r.exit_code, 0) << take << ": " << r.err;
    const std::string said = r.out + r.err;
    EXPECT_NE(said.find(std::string("the built-in template ") + name + " "), std::string::npos) << said;
  }
}

}  // namespace
}  // namespace kinrepair
