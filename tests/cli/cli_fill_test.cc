// End-to-end tests of `kinrepair fill`: the filled C3D keeps everything else, the input is untouched.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "kinrepair/core/file_io.h"
#include "kinrepair/io/c3d.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using testing::data_file;
using testing::quoted;
using testing::run_cli;
using testing::TempDir;

bool refreshed_by_writer(const std::string& group, const std::string& name) {
  if (group == "POINT") return name == "USED" || name == "FRAMES" || name == "SCALE" || name == "DATA_START" || name == "RATE";
  return group == "ANALOG" && name == "USED";
}

TEST(CliFill, FillsARealTakeAndKeepsEverythingElse) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto input = tmp / "01_01.c3d";
  std::filesystem::copy_file(data_file("takes/cmu-01_01/01_01.c3d"), input);
  const std::string before = read_file(input);
  // 01_01's real gaps all touch the first or last frame: 30 frames of RBAC (filled, held), 120 and
  // 2623 frames of RBAC-1 (left: longer than 60).
  const auto r = run_cli("fill " + quoted(input) + " --method spline --fill-edges --max-gap 60 -o " +
                         quoted(tmp / "filled.c3d") +
                         " --json " + quoted(tmp / "report.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("gaps ("), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("with spline"), std::string::npos) << r.out;
  EXPECT_EQ(read_file(input), before);  // input untouched

  const c3d::C3dFile in = c3d::read(input), out = c3d::read(tmp / "filled.c3d");
  // Groups and parameters: the same, in the same order, except what the writer refreshes.
  ASSERT_EQ(out.groups.size(), in.groups.size());
  for (std::size_t g = 0; g < in.groups.size(); ++g) {
    EXPECT_EQ(out.groups[g].name, in.groups[g].name);
    ASSERT_EQ(out.groups[g].parameters.size(), in.groups[g].parameters.size()) << in.groups[g].name;
    for (std::size_t p = 0; p < in.groups[g].parameters.size(); ++p) {
      const auto& a = in.groups[g].parameters[p];
      const auto& b = out.groups[g].parameters[p];
      EXPECT_EQ(b.name, a.name);
      if (!refreshed_by_writer(in.groups[g].name, a.name)) EXPECT_EQ(b.data, a.data) << in.groups[g].name << ":" << a.name;
    }
  }
  EXPECT_EQ(out.analog.channels, in.analog.channels);
  EXPECT_EQ(out.analog.raw, in.analog.raw);
  ASSERT_EQ(out.events.size(), in.events.size());
  for (std::size_t e = 0; e < in.events.size(); ++e) {
    EXPECT_EQ(out.events[e].label, in.events[e].label);
    EXPECT_DOUBLE_EQ(out.events[e].time, in.events[e].time);
  }
  // Points: valid samples unchanged, filled ones marked with residual 0.
  ASSERT_EQ(out.points.frames, in.points.frames);
  ASSERT_EQ(out.points.points, in.points.points);
  int filled = 0, still_missing = 0, missing = 0;
  for (int f = 0; f < in.points.frames; ++f)
    for (int p = 0; p < in.points.points; ++p) {
      if (in.points.valid(f, p)) {
        ASSERT_TRUE(out.points.valid(f, p));
        for (int c = 0; c < 3; ++c) EXPECT_FLOAT_EQ(out.points.position(f, p)[c], in.points.position(f, p)[c]);
        EXPECT_FLOAT_EQ(out.points.residual[out.points.index(f, p)], in.points.residual[in.points.index(f, p)]);
        continue;
      }
      ++missing;
      if (out.points.valid(f, p)) {
        ++filled;
        EXPECT_EQ(out.points.residual[out.points.index(f, p)], 0.0f);
      } else {
        ++still_missing;
      }
    }
  EXPECT_GT(filled, 0);
  const auto report = nlohmann::json::parse(read_file(tmp / "report.json"));
  EXPECT_EQ(report["method"], "spline");
  EXPECT_EQ(report["filled_samples"], filled);
  EXPECT_EQ(report["unfilled_samples"], still_missing);
  EXPECT_EQ(filled + still_missing, missing);
  ASSERT_FALSE(report["gaps"].empty());
  for (const auto& g : report["gaps"]) {
    EXPECT_TRUE(g["marker"].is_string());
    if (!g["filled"].get<bool>()) EXPECT_FALSE(g["why_not"].get<std::string>().empty());
  }
}

TEST(CliFill, RefusesToOverwriteTheInput) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto input = tmp / "01_01.c3d";
  std::filesystem::copy_file(data_file("takes/cmu-01_01/01_01.c3d"), input);
  const std::string before = read_file(input);
  const auto r = run_cli("fill " + quoted(input) + " --method linear -o " + quoted(input));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("is the input"), std::string::npos) << r.err;
  EXPECT_EQ(read_file(input), before);
}

TEST(CliFill, BadMethodOrDonorIsAnErrorNamingIt) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto input = data_file("takes/cmu-01_01/01_01.c3d");
  auto r = run_cli("fill " + quoted(input) + " --method cubic -o " + quoted(tmp / "out.c3d"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("unknown fill method \"cubic\""), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("linear, spline, quintic, pattern, rigid, pca, polynomial, local"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(tmp / "out.c3d"));
  r = run_cli("fill " + quoted(input) + " --method rigid --donors LFHD,NOSE -o " + quoted(tmp / "out.c3d"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("donor \"NOSE\""), std::string::npos) << r.err;
}

TEST(CliFill, HelpHasAnExample) {
  const auto r = run_cli("fill --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("Example:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--max-gap-seconds"), std::string::npos) << r.out;
}

TEST(CliFill, TrcInTrcOutWithDonorLabels) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto trc = tmp / "in.trc";
  auto r = run_cli("convert " + quoted(data_file("takes/cmu-01_01/01_01.c3d")) + " " + quoted(trc));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_cli("fill " + quoted(trc) + " --method pattern --donors LFHD,RFHD,LBHD,RBHD --max-gap-seconds 0.5 -o " +
              quoted(tmp / "out.trc"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("with pattern"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(tmp / "out.trc"));
}

}  // namespace
}  // namespace kinrepair
