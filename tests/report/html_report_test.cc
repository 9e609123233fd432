#include "kinrepair/report/html_report.h"

#include <chrono>
#include <regex>

#include <gtest/gtest.h>

#include "kinrepair/core/error.h"
#include "kinrepair/core/file_io.h"
#include "report/encoding.h"
#include "report_test_support.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using nlohmann::json;
using testing::parse_report_page;

// Decodes the marker stream of a page (`stream` "original" or "repaired", `mask_of(m)` the frames
// it holds) and compares it with the take.
void expect_stream_matches(const testing::ReportPage& page, const std::string& stream, const MarkerTake& take,
                           const std::function<std::vector<std::uint8_t>(int)>& mask_of) {
  std::size_t offset = page.meta["streams"][stream][0].get<std::size_t>();
  const std::size_t end = offset + page.meta["streams"][stream][1].get<std::size_t>();
  for (int m = 0; m < take.num_markers(); ++m) {
    const std::vector<std::uint8_t> mask = mask_of(m);
    std::size_t count = 0;
    for (const auto v : mask) count += v;
    for (int axis = 0; axis < 3; ++axis) {
      const std::vector<double> values = report::read_track(page.data, offset, count, report::kPositionQuantum);
      std::size_t k = 0;
      for (int f = 0; f < take.num_frames(); ++f) {
        if (!mask[f]) continue;
        ASSERT_NEAR(values[k++], take.position(f, m)[axis], 0.5 * report::kPositionQuantum + 1e-9)
            << stream << " marker " << m << " frame " << f;
      }
    }
  }
  EXPECT_EQ(offset, end);
}

TEST(HtmlReport, PageIsSelfContained) {
  ReportInput input;
  input.original = testing::wide_walker_take(300, 20);
  input.title = "walk <test> & co";
  const std::string html = format_html_report(input);
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_NE(html.find("<title>walk &lt;test&gt; &amp; co</title>"), std::string::npos);
  // Nothing is loaded from elsewhere: no element with a src/href to another place, no module imports.
  const std::regex remote(R"re(<(script|link|img|iframe|source|video|audio)\b[^>]*\b(src|href)\s*=)re",
                          std::regex::icase);
  EXPECT_FALSE(std::regex_search(html, remote));
  EXPECT_EQ(html.find("<link"), std::string::npos);
  const testing::ReportPage page = parse_report_page(html);
  EXPECT_GT(page.script.size(), 100'000u);  // three.js is in the page
  EXPECT_EQ(page.script.find("</script"), std::string::npos);
  EXPECT_EQ(page.script.find("import("), std::string::npos);
  EXPECT_EQ(page.meta["format"], "kinrepair-html-report");
  EXPECT_EQ(page.meta["take"]["frames"], 300);
  EXPECT_EQ(page.meta["labels"].size(), 20u);
  EXPECT_TRUE(page.meta["repaired"].is_null());
  // Without a repair the intervals are the gaps.
  EXPECT_EQ(page.meta["intervals_source"], "gaps");
  std::size_t gaps = 0;
  for (int m = 0; m < 20; ++m) gaps += find_gaps(input.original, m).size();
  EXPECT_EQ(page.meta["intervals"].size(), gaps);
}

TEST(HtmlReport, DataRoundTrip) {
  ReportInput input;
  input.original = testing::wide_walker_take(500, 12, 5);
  input.repaired = testing::fake_repair(input.original, 200);
  const std::string html = format_html_report(input);
  const testing::ReportPage page = parse_report_page(html);
  const MarkerTake& take = input.original;
  const MarkerTake& rep = *input.repaired;
  // Validity run lengths.
  for (int m = 0; m < take.num_markers(); ++m) {
    const auto valid = report::expand_runs(page.meta["valid"][m].get<std::vector<int>>());
    ASSERT_EQ(valid.size(), 500u);
    for (int f = 0; f < 500; ++f) ASSERT_EQ(valid[f] != 0, take.valid(f, m)) << m << " " << f;
  }
  expect_stream_matches(page, "original", take, [&](int m) {
    return report::expand_runs(page.meta["valid"][m].get<std::vector<int>>());
  });
  // Repaired: only the samples that differ are carried.
  std::size_t changed_total = 0;
  expect_stream_matches(page, "repaired", rep, [&](int m) {
    auto changed = report::expand_runs(page.meta["repaired"]["changed"][m].get<std::vector<int>>());
    changed.resize(500);
    for (int f = 0; f < 500; ++f) {
      const bool differs = rep.valid(f, m) && (!take.valid(f, m) || (take.position(f, m) - rep.position(f, m)).norm() > 1e-6);
      EXPECT_EQ(changed[f] != 0, differs) << m << " " << f;
      changed_total += changed[f];
    }
    return changed;
  });
  EXPECT_GT(changed_total, 5u);
  // Intervals from the difference: the spike of marker 1 is "modified", the filled gaps "missing".
  EXPECT_EQ(page.meta["intervals_source"], "difference");
  bool spike = false;
  for (const json& iv : page.meta["intervals"])
    if (iv["marker"] == 1 && iv["first"] == 200 && iv["last"] == 204 && iv["reason"] == "modified") spike = true;
  EXPECT_TRUE(spike) << page.meta["intervals"].dump();
}

TEST(HtmlReport, IntervalsComeFromTheRepairReport) {
  ReportInput input;
  input.original = testing::wide_walker_take(400, 6);
  input.repaired = testing::fake_repair(input.original, 100);
  const std::string label = input.original.labels[1];
  input.repair_report_json = json{{"format", "kinrepair-repair-report"},
                             {"version", 1},
                             {"intervals",
                              {{{"marker", label}, {"first", 100}, {"last", 104}, {"reason", "joint-disagreement"},
                                {"fill", "kinematic-cubic"}},
                               {{"marker", "NOPE"}, {"first", 1}, {"last", 2}},
                               {{"marker", label}, {"first", 390}, {"last", 900}, {"reason", "missing"}}}},
                             {"summary", {{"input_solve_rms_mm", 12.5}, {"output_solve_rms_mm", 4.25}}},
                             {"settings", {{"max_gap", 120}}}}
                                .dump();
  input.settings_json = json{{"note", "</script><b>"}}.dump();
  const std::string html = format_html_report(input);
  const testing::ReportPage page = parse_report_page(html);
  EXPECT_EQ(page.meta["intervals_source"], "report");
  ASSERT_EQ(page.meta["intervals"].size(), 2u);
  EXPECT_EQ(page.meta["intervals"][0]["reason"], "joint-disagreement");
  EXPECT_EQ(page.meta["intervals"][0]["fill"], "kinematic-cubic");
  EXPECT_EQ(page.meta["intervals"][1]["last"], 399);  // clamped to the take
  EXPECT_EQ(page.meta["intervals"][1]["fill"], "unknown");
  EXPECT_EQ(page.meta["warnings"].size(), 1u);
  EXPECT_EQ(page.meta["report"]["summary"]["output_solve_rms_mm"], 4.25);
  EXPECT_FALSE(page.meta["report"].contains("intervals"));
  EXPECT_EQ(page.meta["settings"]["note"], "</script><b>");  // survives, escaped in the page
  EXPECT_EQ(html.find("</script><b>"), std::string::npos);
}

TEST(HtmlReport, IntervalsCarryConfidenceEvidenceDecisionAndThoseLeftAsTheyWere) {
  // The review controls read them: confidence, evidence and a decision from the repair's intervals, and
  // its left_intervals listed too, with why they were left.
  ReportInput input;
  input.original = testing::wide_walker_take(400, 6);
  input.repaired = testing::fake_repair(input.original, 100);
  const std::string label = input.original.labels[2];
  input.repair_report_json =
      json{{"format", "kinrepair-repair-report"},
           {"version", 1},
           {"input", "take.c3d"},
           {"intervals",
            {{{"marker", label}, {"first", 10}, {"last", 20}, {"reason", "missing"}, {"confidence", 0.25},
              {"evidence", {"missing"}}, {"decision", "accept"}}}},
           {"left_intervals",
            {{{"marker", label}, {"first", 5}, {"last", 8}, {"reason", "far-from-reference"}, {"confidence", 0.9},
              {"evidence", json::array()}, {"why", "rejected"}, {"decision", "reject"}}}}}
          .dump();
  const testing::ReportPage page = parse_report_page(format_html_report(input));
  ASSERT_EQ(page.meta["intervals"].size(), 2u);
  const json& left = page.meta["intervals"][0];  // sorted by first frame
  EXPECT_EQ(left["first"], 5);
  EXPECT_EQ(left["left"], "rejected");
  EXPECT_EQ(left["decision"], "reject");
  EXPECT_EQ(left["confidence"], 0.9);
  const json& kept = page.meta["intervals"][1];
  EXPECT_FALSE(kept.contains("left"));
  EXPECT_EQ(kept["confidence"], 0.25);
  EXPECT_EQ(kept["evidence"], json::array({"missing"}));
  EXPECT_EQ(kept["decision"], "accept");
  EXPECT_FALSE(page.meta["report"].contains("left_intervals"));
  EXPECT_EQ(page.meta["report"]["input"], "take.c3d");
}

TEST(HtmlReport, SkeletonTrackIsForwardKinematicsInTheLab) {
  Joint root;
  root.name = "root";
  root.channels = {Dof::kTx, Dof::kTy, Dof::kTz, Dof::kRz};
  Joint child;
  child.name = "arm";
  child.parent = 0;
  child.offset = Eigen::Vector3d(10, 0, 0);
  child.end_site = Eigen::Vector3d(0, 5, 0);
  const Skeleton skeleton({root, child}, 0.01);
  Motion motion(2, 4, 0.01);
  motion.at(1, 0) = 100;           // root moves 100 units along x
  motion.at(1, 3) = M_PI / 2;      // and turns a quarter about z
  LabTransform lab;
  lab.scale = 0.01;
  lab.translation = Eigen::Vector3d(0, 0, 1);
  const SkeletonTrack track = skeleton_track(skeleton, motion, lab);
  ASSERT_EQ(track.num_joints(), 3);
  EXPECT_EQ(track.names[2], "arm.end");
  EXPECT_EQ(track.parents, (std::vector<int>{-1, 0, 1}));
  EXPECT_EQ(track.frames, 2);
  EXPECT_TRUE(track.positions[1].isApprox(Eigen::Vector3d(0.1, 0, 1)));
  EXPECT_TRUE(track.positions[2].isApprox(Eigen::Vector3d(0.1, 0.05, 1)));
  EXPECT_TRUE(track.positions[3 + 1].isApprox(Eigen::Vector3d(1.0, 0.1, 1), 1e-9));
  EXPECT_TRUE(track.positions[3 + 2].isApprox(Eigen::Vector3d(0.95, 0.1, 1), 1e-9));
  EXPECT_THROW(skeleton_track(skeleton, Motion(2, 3, 0.01), lab), Error);

  ReportInput input;
  input.original = testing::wide_walker_take(2, 3);
  input.skeleton = track;
  const testing::ReportPage page = parse_report_page(format_html_report(input));
  EXPECT_EQ(page.meta["skeleton"]["names"].size(), 3u);
  std::size_t offset = page.meta["streams"]["skeleton"][0];
  for (int j = 0; j < 3; ++j)
    for (int axis = 0; axis < 3; ++axis) {
      const auto v = report::read_track(page.data, offset, 2, report::kPositionQuantum);
      for (int f = 0; f < 2; ++f) EXPECT_NEAR(v[f], track.positions[f * 3 + j][axis], 1e-4);
    }
}

TEST(HtmlReport, RejectsTakesThatDoNotFit) {
  ReportInput input;
  input.original = testing::wide_walker_take(50, 4);
  input.repaired = testing::wide_walker_take(51, 4);
  EXPECT_THROW(format_html_report(input), Error);
  input.repaired.reset();
  input.repair_report_json = "[]";
  EXPECT_THROW(format_html_report(input), Error);
  input.repair_report_json.reset();
  input.skeleton = SkeletonTrack{{"a", "b"}, {-1, 1}, 0, {}};
  EXPECT_THROW(format_html_report(input), Error);
}

TEST(HtmlReport, WritesAtomicallyAndNeverOverAnInput) {
  testing::TempDir dir;
  ReportInput input;
  input.original = testing::wide_walker_take(20, 3);
  write_html_report(dir / "r.html", input);
  EXPECT_GT(std::filesystem::file_size(dir / "r.html"), 100'000u);
  EXPECT_THROW(write_html_report(dir / "r.html", input, {dir / "r.html"}), FileError);
}

// The issue's size bound: 100 markers x 20,000 frames with a repair, under 30 MB.
TEST(HtmlReportSlow, LargeTakeStaysUnder30MB) {
  ReportInput input;
  input.original = testing::wide_walker_take(20000, 100);
  input.repaired = testing::fake_repair(input.original, 1000);
  const auto t0 = std::chrono::steady_clock::now();
  const std::string html = format_html_report(input);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("20000 frames x 100 markers: %.2f MB in %.2f s\n", html.size() / 1e6, seconds);
  EXPECT_LT(html.size(), 30'000'000u);
}

}  // namespace
}  // namespace kinrepair
