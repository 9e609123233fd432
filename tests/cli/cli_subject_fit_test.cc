// A subject file of another person is refused by the repair (repair/subject_fit.h), unless forced;
// the take's own calibration is not.
#include <filesystem>
#include <regex>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "kinrepair/core/file_io.h"
#include "kinrepair/subject/subject.h"
#include "test_support.h"

namespace kinrepair {
namespace {

namespace fs = std::filesystem;
using testing::data_file;
using testing::quoted;
using testing::run_cli;

TEST(CliSubjectFitSlow, AnotherPersonsSubjectIsRefusedUnlessForced) {
  KINREPAIR_REQUIRE_DATA();
  testing::TempDir dir;
  const fs::path hdm = data_file("takes/hdm05-dg/HDM_dg_06-03_03_120.c3d");
  const fs::path cmu = data_file("takes/cmu-01_01/01_01.c3d");
  // Each person's subject, calibrated from their own take (the calibration's RMS recorded).
  for (const auto& [take, name] : {std::pair{hdm, "hdm.json"}, std::pair{cmu, "cmu01.json"}}) {
    const auto r = run_cli("calibrate --markers " + quoted(take) + " --template cmu41 -o " + quoted(dir / name));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const Subject own = read_subject(dir / "hdm.json");
  ASSERT_GT(own.calibration_rms_m, 0.0);
  ASSERT_LT(own.calibration_rms_m, 0.02);
  const double other_rms = read_subject(dir / "cmu01.json").calibration_rms_m;
  ASSERT_GT(other_rms, 0.0);

  // Its own subject fits: repaired, no warning.
  auto r = run_cli("repair " + quoted(hdm) + " --subject " + quoted(dir / "hdm.json") + " -o " +
                   quoted(dir / "own.c3d") + " --json " + quoted(dir / "own.json") + " --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.find("warning"), std::string::npos) << r.out;
  const nlohmann::json fit = nlohmann::json::parse(read_file(dir / "own.json"))["summary"]["subject_fit"];
  EXPECT_TRUE(fit["fits"].get<bool>());
  EXPECT_TRUE(fit["from_calibration"].get<bool>());
  EXPECT_NEAR(fit["bound_mm"].get<double>(), 1e3 * std::max(1.5 * own.calibration_rms_m, own.calibration_rms_m + 0.005),
              1e-9);

  // Subject 01's on HDM05's take: refused, nothing written, the figures in the message.
  r = run_cli("repair " + quoted(hdm) + " --subject " + quoted(dir / "cmu01.json") + " -o " + quoted(dir / "x.c3d") +
              " --threads 2");
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.err.find("cmu01.json: the subject's solve of the take leaves a quarter of the markers"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("--force-subject"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "x.c3d"));
  std::smatch m;
  const std::string err = r.err;
  ASSERT_TRUE(std::regex_search(err, m, std::regex(R"(markers ([0-9.]+) mm or more from it \(median frame\), beyond the ([0-9.]+) mm)"))) << err;
  const double median = std::stod(m[1]), bound = std::stod(m[2]);
  EXPECT_GT(median, bound);
  EXPECT_NEAR(bound, 1e3 * std::max(1.5 * other_rms, other_rms + 0.005), 0.06);
  // Forced: repaired, with the warning on the summary line and in the report.
  r = run_cli("repair " + quoted(hdm) + " --subject " + quoted(dir / "cmu01.json") + " -o " + quoted(dir / "x.c3d") +
              " --json " + quoted(dir / "x.json") + " --force-subject --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("warning: the subject's solve of the take leaves a quarter of the markers"), std::string::npos) << r.out;
  EXPECT_FALSE(nlohmann::json::parse(read_file(dir / "x.json"))["summary"]["subject_fit"]["fits"].get<bool>());

  // Without a recorded calibration the bar is 12 mm.
  nlohmann::json j = nlohmann::json::parse(read_file(dir / "cmu01.json"));
  j.erase("calibration");
  write_file_atomically(dir / "bare.json", j.dump());
  r = run_cli("repair " + quoted(hdm) + " --subject " + quoted(dir / "bare.json") + " -o " + quoted(dir / "y.c3d") +
              " --threads 2");
  if (median > 12.0) {
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("beyond the 12.0 mm allowed for a subject without a recorded calibration"), std::string::npos)
        << r.err;
  } else {
    EXPECT_EQ(r.exit_code, 0) << r.err;
  }
}

}  // namespace
}  // namespace kinrepair
