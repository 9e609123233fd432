// End-to-end tests of the kinrepair executable: exit codes, messages, JSON, files written.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "kinrepair/io/c3d.h"
#include "kinrepair/io/trc.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using testing::data_file;
using testing::run_cli;
using testing::quoted;
using testing::TempDir;


int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

TEST(CliInfo, JsonOfARealTakeMatchesAnIndependentReader) {
  KINREPAIR_REQUIRE_DATA();
  const auto r = run_cli("info --json " + quoted(data_file("takes/cmu-01_01/01_01.c3d")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  // ezc3d (reference/ezc3d-summary.jsonl): 42 points, 2751 frames, first 39 counted from 0, 120 Hz,
  // 2773 invalid samples, no zero-coded ones.
  EXPECT_EQ(j["format"], "C3D");
  EXPECT_EQ(j["frames"], 2751);
  EXPECT_EQ(j["first_frame"], 40);
  EXPECT_DOUBLE_EQ(j["rate"].get<double>(), 120.0);
  EXPECT_EQ(j["units"], "mm");
  EXPECT_EQ(j["analog_channels"], 0);
  ASSERT_EQ(j["markers"].size(), 42u);
  int missing = 0;
  for (const auto& m : j["markers"]) {
    missing += m["missing_frames"].get<int>();
    EXPECT_LE(m["longest_gap"].get<int>(), m["missing_frames"].get<int>());
    EXPECT_EQ(m["gaps"].get<int>() == 0, m["missing_frames"].get<int>() == 0);
  }
  EXPECT_EQ(missing, 2773);
  EXPECT_TRUE(j.contains("events"));
}

TEST(CliInfo, TextTableListsEveryMarker) {
  KINREPAIR_REQUIRE_DATA();
  const auto r = run_cli("info " + quoted(data_file("takes/cmu-135_02/135_02.c3d")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("5202"), std::string::npos);
  EXPECT_NE(r.out.find("male:LFHD"), std::string::npos);
  EXPECT_NE(r.out.find("male:RTOE"), std::string::npos);
}

TEST(CliInfo, MalformedFileGivesOneClearLineAndNonZeroExit) {
  KINREPAIR_REQUIRE_DATA();
  for (const char* bad : {"c3d/btk/others/Empty.c3d", "trc/btk/Empty.trc"}) {
    const auto r = run_cli("info " + quoted(data_file(bad)));
    EXPECT_NE(r.exit_code, 0) << bad;
    EXPECT_EQ(count_lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(bad), std::string::npos) << "the message names the file: " << r.err;
    EXPECT_TRUE(r.out.empty());
  }
}

TEST(CliInfo, MissingFileAndUnknownFormat) {
  TempDir tmp;
  auto r = run_cli("info " + quoted(tmp / "nope.c3d"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("nope.c3d"), std::string::npos);
  { std::ofstream(tmp / "notes.txt") << "hello"; }
  r = run_cli("info " + quoted(tmp / "notes.txt"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("unknown file format"), std::string::npos) << r.err;
}

TEST(CliSynth, WritesATakeThatInfoReads) {
  TempDir tmp;
  auto r = run_cli("synth -o " + quoted(tmp / "w.c3d") + " --frames 240 --seed 3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_cli("info --json " + quoted(tmp / "w.c3d"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["frames"], 240);
  EXPECT_EQ(j["markers"].size(), 35u);
}

TEST(CliConvert, C3dToTrcAndBackKeepsTheMarkers) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto src = data_file("takes/cmu-01_01/01_01.c3d");
  auto r = run_cli("convert " + quoted(src) + " " + quoted(tmp / "a.trc"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("cannot hold"), std::string::npos) << "says what TRC drops: " << r.err;
  r = run_cli("convert " + quoted(tmp / "a.trc") + " " + quoted(tmp / "b.c3d"));
  ASSERT_EQ(r.exit_code, 0) << r.err;

  const MarkerTake a = c3d::to_marker_take(c3d::read(src));
  const MarkerTake b = c3d::to_marker_take(c3d::read(tmp / "b.c3d"));
  ASSERT_EQ(a.num_frames(), b.num_frames());
  ASSERT_EQ(a.num_markers(), b.num_markers());
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_EQ(a.first_frame, b.first_frame);
  EXPECT_DOUBLE_EQ(a.rate, b.rate);
  EXPECT_EQ(a.valid_mask(), b.valid_mask());
  double worst = 0;
  for (int f = 0; f < a.num_frames(); ++f)
    for (int m = 0; m < a.num_markers(); ++m)
      if (a.valid(f, m)) worst = std::max(worst, (a.position(f, m) - b.position(f, m)).norm());
  EXPECT_LT(worst, 1e-6) << "metres";
}

TEST(CliConvert, NeverOverwritesTheInput) {
  TempDir tmp;
  ASSERT_EQ(run_cli("synth -o " + quoted(tmp / "w.c3d") + " --frames 10").exit_code, 0);
  const auto before = std::filesystem::file_size(tmp / "w.c3d");
  const auto r = run_cli("convert " + quoted(tmp / "w.c3d") + " " + quoted(tmp / "w.c3d"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("overwrite"), std::string::npos) << r.err;
  EXPECT_EQ(std::filesystem::file_size(tmp / "w.c3d"), before);
}

TEST(CliConvert, MarkersToSkeletonIsRefusedWithAReason) {
  TempDir tmp;
  ASSERT_EQ(run_cli("synth -o " + quoted(tmp / "w.c3d") + " --frames 10").exit_code, 0);
  const auto r = run_cli("convert " + quoted(tmp / "w.c3d") + " " + quoted(tmp / "w.bvh"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("solve"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(tmp / "w.bvh"));
}

TEST(CliConvert, AmcToBvhNeedsTheSkeletonAndKeepsFramesAndJoints) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto amc = data_file("takes/hdm05-dg/HDM_dg_06-03_03_120.amc");
  const auto asf = data_file("takes/hdm05-dg/HDM_dg.asf");
  auto r = run_cli("convert " + quoted(amc) + " " + quoted(tmp / "a.bvh"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--skeleton"), std::string::npos) << r.err;
  r = run_cli("convert " + quoted(amc) + " " + quoted(tmp / "a.bvh") + " --skeleton " + quoted(asf));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_cli("info --json " + quoted(tmp / "a.bvh"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto bvh = nlohmann::json::parse(r.out);
  r = run_cli("info --json " + quoted(amc) + " --skeleton " + quoted(asf));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto src = nlohmann::json::parse(r.out);
  // The AMC text has one frame-number line per frame: count them independently.
  const std::string text = [&] {
    std::ifstream in(amc);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  int frame_lines = 0;
  for (std::size_t pos = 0; pos < text.size();) {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    const std::string line = text.substr(pos, end - pos);
    if (!line.empty() && std::isdigit(static_cast<unsigned char>(line[0]))) ++frame_lines;
    pos = end + 1;
  }
  EXPECT_EQ(src["frames"], frame_lines);
  EXPECT_EQ(bvh["frames"], src["frames"]);
  EXPECT_EQ(bvh["joints"], src["joints"]);
  EXPECT_EQ(bvh["joints"].size(), 31u);  // root + the 30 bones of the CMU/HDM05 topology
  EXPECT_NEAR(bvh["rate"].get<double>(), 120.0, 1e-6);
}

}  // namespace
}  // namespace kinrepair
