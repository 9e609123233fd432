// kinrepair repair --decisions / --min-confidence: the review loop on a made, corrupted take.
#include <cstring>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "kinrepair/core/file_io.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/repair/decisions.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using nlohmann::json;
using testing::quoted;
using testing::run_cli;
using testing::TempDir;

// A walker broken by `corrupt` (gaps, swaps, spikes, shifts), repaired once without decisions.
struct Broken {
  std::filesystem::path take, plain_c3d, plain_json;
  json report;
};

Broken broken_and_repaired(const TempDir& tmp) {
  Broken b;
  const auto clean = tmp / "clean.c3d";
  b.take = tmp / "broken.c3d";
  EXPECT_EQ(run_cli("synth -o " + quoted(clean) + " --frames 600 --gaps 0").exit_code, 0);
  const auto c = run_cli("corrupt " + quoted(clean) + " -o " + quoted(b.take) + " --truth " + quoted(tmp / "truth.json") +
                         " --seed 1 --profile default");
  EXPECT_EQ(c.exit_code, 0) << c.err;
  b.plain_c3d = tmp / "plain.c3d";
  b.plain_json = tmp / "plain.json";
  const auto r = run_cli("repair " + quoted(b.take) + " -o " + quoted(b.plain_c3d) + " --json " + quoted(b.plain_json) +
                         " --threads 2");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  b.report = json::parse(read_file(b.plain_json));
  return b;
}

std::string repair_args(const Broken& b, const std::filesystem::path& out) {
  return "repair " + quoted(b.take) + " -o " + quoted(out) + " --threads 2";
}

// Each test runs whole repairs of a 2400-frame take: CliReviewSlow, skipped under the sanitizers (where
// they took 25-35 s each); the decisions parser runs there through RepairDecisions and the fuzz target.
TEST(CliReviewSlow, ARejectedIntervalIsTheInputBitForBitTheRestThePlainRepairAndTheOutputReproducible) {
  TempDir tmp;
  const Broken b = broken_and_repaired(tmp);
  const json& intervals = b.report["intervals"];
  ASSERT_GE(intervals.size(), 3u);
  // One interval of an observed marker (a swap, spike or shift) and one gap, where there are both.
  std::vector<json> picks;
  for (const json& iv : intervals)
    if (iv["reason"] != "missing" && iv["frames_missing"] == 0) { picks.push_back(iv); break; }
  for (const json& iv : intervals)
    if (iv["reason"] == "missing") { picks.push_back(iv); break; }
  ASSERT_FALSE(picks.empty());
  DecisionsFile d;
  d.input = b.take.string();
  d.frames = b.report["frames"].get<int>();
  d.markers = b.report["markers"].get<int>();
  for (const json& iv : picks)
    d.decisions.push_back({iv["marker"].get<std::string>(), iv["first"].get<int>(), iv["last"].get<int>(),
                           IntervalDecision::Kind::kReject});
  const auto decisions = tmp / "decisions.json";
  write_file_atomically(decisions, format_decisions(d));

  const auto out = tmp / "reviewed.c3d", again = tmp / "again.c3d", out_json = tmp / "reviewed.json";
  const auto r = run_cli(repair_args(b, out) + " --decisions " + quoted(decisions) + " --json " + quoted(out_json));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find(std::to_string(picks.size()) + " intervals left as they were (" + std::to_string(picks.size()) +
                       " rejected by --decisions"),
            std::string::npos)
      << r.out;
  const json report = json::parse(read_file(out_json));
  ASSERT_EQ(report["left_intervals"].size(), picks.size());
  for (const json& left : report["left_intervals"]) {
    EXPECT_EQ(left["why"], "rejected");
    EXPECT_EQ(left["decision"], "reject");
  }
  // The final solve is of the take as decided (the put-back samples pull it).
  EXPECT_NE(report["summary"]["output_solve_rms_mm"].get<double>(), b.report["summary"]["output_solve_rms_mm"].get<double>());
  EXPECT_EQ(report["intervals"].size(), intervals.size() - picks.size());
  EXPECT_EQ(report["summary"]["intervals_left"]["rejected"].get<int>(), static_cast<int>(picks.size()));
  EXPECT_EQ(report["settings"]["decisions_file"], decisions.string());

  // Point by point: the rejected intervals' samples are the input's file samples (coordinates and
  // residual), every other sample the plain repair's.
  const c3d::C3dFile in = c3d::read(b.take), plain = c3d::read(b.plain_c3d), reviewed = c3d::read(out);
  const MarkerTake labels = c3d::to_marker_take(in);
  ASSERT_EQ(reviewed.points.xyz.size(), plain.points.xyz.size());
  std::vector<std::uint8_t> rejected(in.points.xyz.size() / 3, 0);
  for (const json& iv : picks) {
    const int point = labels.source_point(labels.find_marker(iv["marker"].get<std::string>()));
    for (int f = iv["first"].get<int>(); f <= iv["last"].get<int>(); ++f) rejected[in.points.index(f, point)] = 1;
  }
  long differing = 0;
  for (std::size_t i = 0; i < rejected.size(); ++i) {
    const c3d::C3dFile& expected = rejected[i] ? in : plain;
    ASSERT_EQ(std::memcmp(&reviewed.points.xyz[3 * i], &expected.points.xyz[3 * i], 3 * sizeof(float)), 0) << "sample " << i;
    ASSERT_EQ(std::memcmp(&reviewed.points.residual[i], &expected.points.residual[i], sizeof(float)), 0) << "sample " << i;
    differing += rejected[i] && std::memcmp(&plain.points.xyz[3 * i], &in.points.xyz[3 * i], 3 * sizeof(float)) != 0;
  }
  EXPECT_GT(differing, 0);  // the plain repair did change them
  // The same decisions again: the same bytes.
  ASSERT_EQ(run_cli(repair_args(b, again) + " --decisions " + quoted(decisions)).exit_code, 0);
  EXPECT_EQ(read_file(again), read_file(out));
}

TEST(CliReviewSlow, ADecisionThatMatchesNothingIsAnErrorAndNothingIsWritten) {
  TempDir tmp;
  const Broken b = broken_and_repaired(tmp);
  const json& iv = b.report["intervals"][0];
  const auto decisions = tmp / "decisions.json";
  write_file_atomically(decisions, json{{"format", "kinrepair-decisions"},
                             {"version", 1},
                             {"decisions",
                              json::array({{{"marker", iv["marker"]},
                                            {"first", iv["first"]},
                                            {"last", iv["last"].get<int>() + 1},
                                            {"decision", "reject"}}})}}
                            .dump());
  const auto out = tmp / "out.c3d";
  const auto r = run_cli(repair_args(b, out) + " --decisions " + quoted(decisions) + " --json " + quoted(tmp / "out.json"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("matches no interval of this repair"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(iv["marker"].get<std::string>()), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_FALSE(std::filesystem::exists(tmp / "out.json"));
}

TEST(CliReviewSlow, AMalformedOrForeignDecisionsFileIsAClearErrorAndNothingIsWritten) {
  TempDir tmp;
  const auto take = tmp / "walker.c3d";
  ASSERT_EQ(run_cli("synth -o " + quoted(take) + " --frames 300").exit_code, 0);
  const auto out = tmp / "out.c3d";
  auto repair = [&](const std::string& text) {
    write_file_atomically(tmp / "d.json", text);
    return run_cli("repair " + quoted(take) + " -o " + quoted(out) + " --decisions " + quoted(tmp / "d.json"));
  };
  auto r = repair(R"({"format": "kinrepair-decisions", "version": 1, "decisions": [{"marker": "LKNE", "first": 3,)");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("d.json: byte "), std::string::npos) << r.err;
  r = repair(R"({"format": "kinrepair-decisions", "version": 1, "decisions": [{"marker": "LKNE", "first": 3, "last": 9, "decision": "drop"}]})");
  EXPECT_NE(r.err.find("/decisions/0/decision: must be \"accept\" or \"reject\""), std::string::npos) << r.err;
  // Made on a take of other frames.
  r = repair(R"({"format": "kinrepair-decisions", "version": 1, "input": "other.c3d", "frames": 301, "decisions": []})");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("301 frames (other.c3d), this take has 300"), std::string::npos) << r.err;
  // Several takes.
  r = run_cli("repair " + quoted(take) + " " + quoted(take) + " --out-dir " + quoted(tmp / "out") + " --decisions " +
              quoted(tmp / "d.json"));
  EXPECT_NE(r.err.find("--decisions belongs to one take"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_FALSE(std::filesystem::exists(tmp / "out"));
}

TEST(CliReviewSlow, MinConfidenceIsCheckedAppliedAndRecorded) {
  TempDir tmp;
  const auto take = tmp / "walker.c3d";
  ASSERT_EQ(run_cli("synth -o " + quoted(take) + " --frames 300").exit_code, 0);
  const auto out = tmp / "out.c3d";
  auto r = run_cli("repair " + quoted(take) + " -o " + quoted(out) + " --min-confidence 1.5");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_FALSE(std::filesystem::exists(out));
  r = run_cli("repair " + quoted(take) + " -o " + quoted(out) + " --min-confidence 0.5 --json " + quoted(tmp / "r.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("below --min-confidence 0.5"), std::string::npos) << r.out;
  const json report = json::parse(read_file(tmp / "r.json"));
  EXPECT_EQ(report["settings"]["min_confidence"], 0.5);
  // Whatever the confidences are: the left ones below the bar, the kept ones at or above it.
  for (const json& iv : report["intervals"]) EXPECT_GE(iv["confidence"].get<double>(), 0.5);
  for (const json& iv : report["left_intervals"]) {
    EXPECT_LT(iv["confidence"].get<double>(), 0.5);
    EXPECT_EQ(iv["why"], "low-confidence");
  }
  EXPECT_EQ(report["summary"]["intervals_left"]["low-confidence"].get<std::size_t>(), report["left_intervals"].size());
}

}  // namespace
}  // namespace kinrepair
