// kinrepair report end to end: the page is written, inputs are checked, errors are one line.
#include <gtest/gtest.h>

#include <fstream>

#include "kinrepair/core/file_io.h"
#include "report_test_support.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using testing::quoted;
using testing::run_cli;
using testing::TempDir;

TEST(CliReport, WritesAPageOfATakeAndItsRepair) {
  TempDir dir;
  ASSERT_EQ(run_cli("synth -o " + quoted(dir / "take.c3d") + " --frames 300").exit_code, 0);
  ASSERT_EQ(run_cli("convert " + quoted(dir / "take.c3d") + " " + quoted(dir / "same.c3d")).exit_code, 0);
  {
    std::ofstream json(dir / "repair.json");
    json << R"({"format": "kinrepair-repair-report", "version": 1, "intervals": [], "summary": {"seconds": 1}})";
  }
  const auto r = run_cli("report " + quoted(dir / "take.c3d") + " --repaired " + quoted(dir / "same.c3d") + " --json " +
                         quoted(dir / "repair.json") + " --title Walk -o " + quoted(dir / "r.html"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("wrote"), std::string::npos);
  const testing::ReportPage page = testing::parse_report_page(read_file(dir / "r.html"));
  EXPECT_EQ(page.meta["title"], "Walk");
  EXPECT_EQ(page.meta["take"]["frames"], 300);
  EXPECT_EQ(page.meta["intervals_source"], "report");
  EXPECT_EQ(page.meta["report"]["summary"]["seconds"], 1);
}

TEST(CliReport, RejectsBadInputsInOneLine) {
  TempDir dir;
  ASSERT_EQ(run_cli("synth -o " + quoted(dir / "take.c3d") + " --frames 50").exit_code, 0);
  ASSERT_EQ(run_cli("synth -o " + quoted(dir / "long.c3d") + " --frames 60").exit_code, 0);
  auto r = run_cli("report " + quoted(dir / "take.c3d") + " --repaired " + quoted(dir / "long.c3d") + " -o " +
                   quoted(dir / "r.html"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("not the same take"), std::string::npos) << r.err;
  r = run_cli("report " + quoted(dir / "take.c3d") + " --bvh x.bvh -o " + quoted(dir / "r.html"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--subject"), std::string::npos) << r.err;
  {
    std::ofstream bad(dir / "bad.json");
    bad << "{ nope";
  }
  r = run_cli("report " + quoted(dir / "take.c3d") + " --json " + quoted(dir / "bad.json") + " -o " + quoted(dir / "r.html"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("bad.json"), std::string::npos) << r.err;
  r = run_cli("report " + quoted(dir / "take.c3d") + " -o " + quoted(dir / "take.c3d"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_FALSE(std::filesystem::exists(dir / "r.html"));
}

}  // namespace
}  // namespace kinrepair
