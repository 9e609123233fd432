// End-to-end tests of `kinrepair calibrate --template` (calibration from markers alone): the subject file
// is written and reads back, a solve with it meets the bar, and bad inputs give clear errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <fstream>
#include <nlohmann/json.hpp>

#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/io/trc.h"
#include "kinrepair/subject/subject.h"
#include "kinrepair/templates/builtin.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using testing::data_file;
using testing::quoted;
using testing::run_cli;
using testing::TempDir;

// The first `frames` frames of a real take as a TRC, labels passed through `rename`.
std::filesystem::path short_trc(const TempDir& tmp, const std::string& c3d, int frames,
                                const std::function<std::string(const std::string&)>& rename = nullptr) {
  const MarkerTake full = read_marker_take(data_file(c3d));
  MarkerTake t(frames, full.num_markers());
  t.rate = full.rate;
  t.labels = full.labels;
  if (rename)
    for (auto& l : t.labels) l = rename(l);
  for (int f = 0; f < frames; ++f)
    for (int m = 0; m < full.num_markers(); ++m)
      if (full.valid(f, m)) t.set(f, m, full.position(f, m));
  const auto path = tmp / "take.trc";
  trc::write(path, trc::from_marker_take(t));
  return path;
}

// The whole of 01_01 (another person than the template's, with gaps): calibrate, read back, solve.
TEST(CliCalibrateTemplateSlow, CalibratesTake01_01AndTheSolveMeetsTheBar) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto take = data_file("takes/cmu-01_01/01_01.c3d");
  auto r = run_cli("calibrate --markers " + quoted(take) + " --template cmu41 -o " + quoted(tmp / "01.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("sample frames"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("bone scales:"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("wrote"), std::string::npos) << r.err;
  // Reads back: the template's topology and markers, this person's bones.
  const Subject s = read_subject(tmp / "01.json");
  EXPECT_EQ(s.layout.num_markers(), 41);
  EXPECT_EQ(s.skeleton.num_joints(), 31);
  EXPECT_EQ(s.name, "01_01");
  EXPECT_NO_THROW(s.validate());
  // The solve of the whole take with it: marker RMS below the 1.5 cm (measured 6.9 mm).
  r = run_cli("solve " + quoted(take) + " --subject " + quoted(tmp / "01.json") + " -o " + quoted(tmp / "01.bvh") +
              " --json " + quoted(tmp / "01.stats.json") + " --compare-motion " +
              quoted(data_file("takes/cmu-01_01/01_01.amc")) + " --compare-skeleton " +
              quoted(data_file("takes/cmu-01_01/01.asf")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json stats = nlohmann::json::parse(read_file(tmp / "01.stats.json"));
  EXPECT_EQ(stats["summary"]["frames"].get<int>(), 2751);
  EXPECT_LT(stats["summary"]["marker_rms"].get<double>(), 0.015);
  EXPECT_LT(stats["summary"]["marker_rms"].get<double>(), 0.009);
  // Joint positions against Vicon's own solve (its own skeleton): a few centimetres (docs/calibration.md).
  EXPECT_LT(stats["comparison"]["mean_joint_position_difference"].get<double>(), 0.05);
  EXPECT_TRUE(std::filesystem::exists(tmp / "01.bvh"));
}

TEST(CliCalibrateTemplate, UnknownTemplateListsTheAvailableOnes) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto r = run_cli("calibrate --markers " + quoted(data_file("takes/hdm05-dg/HDM_dg_06-03_03_120.c3d")) +
                         " --template nope -o " + quoted(tmp / "s.json"));
  EXPECT_EQ(r.exit_code, 1);
  std::string names;
  for (const auto& n : builtin_template_names()) names += (names.empty() ? "" : ", ") + n;
  EXPECT_NE(r.err.find("unknown template 'nope' (available: " + (names.empty() ? "none" : names) + ")"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("cmu41"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(tmp / "s.json"));
}

TEST(CliCalibrateTemplate, TakeWithOtherLabelsListsTheMissingOnes) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  // Every label renamed: nothing of the template is found.
  const auto trc = short_trc(tmp, "takes/cmu-01_01/01_01.c3d", 50, [](const std::string& l) { return "X" + l; });
  const auto r = run_cli("calibrate --markers " + quoted(trc) + " --template cmu41 -o " + quoted(tmp / "s.json"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("only 0 of the template's 41 markers are in the take"), std::string::npos) << r.err;
  for (const char* label : {"LFHD", "RFHD", "C7", "STRN", "LTOE", "RMT5"})
    EXPECT_NE(r.err.find(label), std::string::npos) << label << ": " << r.err;
  EXPECT_FALSE(std::filesystem::exists(tmp / "s.json"));
}

TEST(CliCalibrateTemplate, NeverWritesOverTheInput) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto trc = short_trc(tmp, "takes/hdm05-dg/HDM_dg_06-03_03_120.c3d", 202);
  const std::string before = read_file(trc);
  const auto r = run_cli("calibrate --markers " + quoted(trc) + " --template cmu41 -o " + quoted(trc));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_FALSE(r.err.empty());
  EXPECT_EQ(read_file(trc), before);
  // --skeleton belongs to --motion.
  const auto s = run_cli("calibrate --markers " + quoted(trc) + " --template cmu41 --skeleton x.asf -o " +
                         quoted(tmp / "s.json"));
  EXPECT_EQ(s.exit_code, 1);
  EXPECT_NE(s.err.find("--skeleton goes with --motion"), std::string::npos) << s.err;
}

}  // namespace
}  // namespace kinrepair
