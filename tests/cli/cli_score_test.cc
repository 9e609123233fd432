// End-to-end tests of `kinrepair score`: the same figures as eval's for the same files, pooling over
// truths, markers matched by label, and clear errors for files of another take.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "kinrepair/core/file_io.h"
#include "kinrepair/io/c3d.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using testing::quoted;
using testing::run_cli;
using testing::TempDir;

std::filesystem::path synth_take(const TempDir& tmp, const std::string& name = "clean.c3d", int frames = 240) {
  const auto path = tmp / name;
  const auto r = run_cli("synth -o " + quoted(path) + " --frames " + std::to_string(frames) + " --gaps 0");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return path;
}

void corrupt(const std::filesystem::path& clean, const std::filesystem::path& broken,
             const std::filesystem::path& truth, int seed, const std::string& profile) {
  const auto r = run_cli("corrupt " + quoted(clean) + " -o " + quoted(broken) + " --truth " + quoted(truth) +
                         " --seed " + std::to_string(seed) + " --profile " + profile);
  ASSERT_EQ(r.exit_code, 0) << r.err;
}

nlohmann::json read_json(const std::filesystem::path& path) { return nlohmann::json::parse(read_file(path)); }

const nlohmann::json& row(const nlohmann::json& report, const std::string& method) {
  for (const auto& r : report["rows"])
    if (r["method"] == method) return r;
  ADD_FAILURE() << "no row " << method;
  static const nlohmann::json none;
  return none;
}

// Two rows hold the same figures (numbers to `tolerance`, nulls alike); seconds and files left out, and
// the rotations unless `rotations`.
void expect_same_scores(const nlohmann::json& a, const nlohmann::json& b, double tolerance, bool rotations = true,
                        const std::string& where = "") {
  ASSERT_EQ(a.type(), b.type()) << where;
  if (a.is_object()) {
    for (auto it = a.begin(); it != a.end(); ++it) {
      if (it.key() == "method" || it.key() == "seconds" || it.key() == "files") continue;
      if (!rotations && it.key() == "drot_deg") continue;
      ASSERT_TRUE(b.contains(it.key())) << where + "/" + it.key();
      expect_same_scores(it.value(), b.at(it.key()), tolerance, rotations, where + "/" + it.key());
    }
  } else if (a.is_number()) {
    EXPECT_NEAR(a.get<double>(), b.get<double>(), tolerance) << where;
  } else {
    EXPECT_EQ(a, b) << where;
  }
}

// The broken take scored as "repaired" is eval's original row, pooled over two seeds, with and without
// --broken (the corruption made again from the truth); the clean take scores Δpos 0.
void expect_broken_scores_as_original(const std::string& profile) {
  TempDir tmp;
  const auto clean = synth_take(tmp);
  for (int seed : {1, 2})
    corrupt(clean, tmp / ("b" + std::to_string(seed) + ".c3d"), tmp / ("t" + std::to_string(seed) + ".json"), seed,
            profile);
  auto r = run_cli("eval --clean " + quoted(clean) + " --template cmu41 --methods original --seeds 1-2" +
                   " --profile " + profile + " --json " + quoted(tmp / "eval.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string pairs = " --truth " + quoted(tmp / "t1.json") + " --truth " + quoted(tmp / "t2.json");
  const std::string brokens = " --broken " + quoted(tmp / "b1.c3d") + " --broken " + quoted(tmp / "b2.c3d");
  r = run_cli("score --clean " + quoted(clean) + " --template cmu41" + pairs + brokens +
              " --repaired original=" + quoted(tmp / "b1.c3d") + " --repaired original=" + quoted(tmp / "b2.c3d") +
              " --repaired clean=" + quoted(clean) + " --repaired clean=" + quoted(clean) + " --json " +
              quoted(tmp / "score.json") + " --markdown " + quoted(tmp / "score.md"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("| original |"), std::string::npos) << r.out;
  const nlohmann::json eval = read_json(tmp / "eval.json"), score = read_json(tmp / "score.json");
  ASSERT_EQ(score["rows"].size(), 2u);
  EXPECT_EQ(score["seeds"], nlohmann::json::array({1, 2}));
  EXPECT_EQ(score["rows"][0]["takes"], 2);
  EXPECT_TRUE(score["rows"][0]["seconds"].is_null());
  // Gaps only: the broken file holds eval's corrupted take exactly, and every figure is eval's. Other
  // kinds: the file holds floats where eval's take holds doubles (spikes, shifts and noise differ by
  // float rounding, under a micrometre), which moves the solves of the frames 50 cm spikes throw far
  // off by up to 0.2°; every other figure is eval's.
  const bool exact = profile == "gaps";
  expect_same_scores(row(eval, "original"), row(score, "original"), exact ? 1e-12 : 1e-4, exact);
  const nlohmann::json& c = row(score, "clean");
  EXPECT_EQ(c["dpos_cm"].get<double>(), 0.0);
  // The clean markers' scoring solve is the clean solve itself (it starts where that one started).
  EXPECT_EQ(c["drot_deg"].get<double>(), 0.0);
  EXPECT_EQ(c["unrepaired"].get<double>(), 0.0);
  EXPECT_EQ(c["clean_moved"], 0);

  // Without --broken: the same figures.
  r = run_cli("score --clean " + quoted(clean) + " --template cmu41" + pairs + " --repaired original=" +
              quoted(tmp / "b1.c3d") + " --repaired original=" + quoted(tmp / "b2.c3d") + " --json " +
              quoted(tmp / "rebuilt.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_same_scores(row(score, "original"), row(read_json(tmp / "rebuilt.json"), "original"), exact ? 1e-12 : 1e-4,
                     exact);

  // Markers in another order are matched by label: the same figures.
  c3d::C3dFile file = c3d::read(tmp / "b1.c3d");
  const MarkerTake take = c3d::to_marker_take(file);
  std::vector<int> reversed(static_cast<std::size_t>(take.num_markers()));
  for (int k = 0; k < take.num_markers(); ++k) reversed[static_cast<std::size_t>(k)] = take.num_markers() - 1 - k;
  MarkerTake shuffled = select_columns(take, reversed);
  shuffled.source_points.clear();
  c3d::write(tmp / "reversed.c3d", c3d::from_marker_take(shuffled));
  r = run_cli("score --clean " + quoted(clean) + " --template cmu41 --truth " + quoted(tmp / "t1.json") +
              " --repaired " + quoted(tmp / "reversed.c3d") + " --repaired original=" + quoted(tmp / "b1.c3d") +
              " --json " + quoted(tmp / "reversed.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json rev = read_json(tmp / "reversed.json");
  expect_same_scores(row(rev, "original"), row(rev, "repaired"), 1e-12);
}

TEST(CliScoreSlow, BrokenTakeIsEvalsOriginalRowAndCleanScoresZero) { expect_broken_scores_as_original("gaps"); }

TEST(CliScoreSlow, BrokenTakeIsEvalsOriginalRowWithEveryKind) { expect_broken_scores_as_original("default"); }

// The repair CLI's output scored is eval's kinematic-robust row (same subject, profile gaps, seed 1):
// the broken file holds the clean take's samples exactly, so both repairs see the same input.
void expect_repair_scores_like_eval(const std::filesystem::path& clean, const std::filesystem::path& subject,
                                    const TempDir& tmp) {
  corrupt(clean, tmp / "broken.c3d", tmp / "truth.json", 1, "gaps");
  auto r = run_cli("repair " + quoted(tmp / "broken.c3d") + " --subject " + quoted(subject) + " -o " +
                   quoted(tmp / "repaired.c3d"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_cli("eval --clean " + quoted(clean) + " --subject " + quoted(subject) +
              " --methods original,kinematic-robust --seeds 1 --profile gaps --json " + quoted(tmp / "eval.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_cli("score --clean " + quoted(clean) + " --subject " + quoted(subject) + " --truth " +
              quoted(tmp / "truth.json") + " --broken " + quoted(tmp / "broken.c3d") + " --repaired kinematic-robust=" +
              quoted(tmp / "repaired.c3d") + " --repaired original=" + quoted(tmp / "broken.c3d") + " --json " +
              quoted(tmp / "score.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json eval = read_json(tmp / "eval.json"), score = read_json(tmp / "score.json");
  const nlohmann::json &e = row(eval, "kinematic-robust"), &s = row(score, "kinematic-robust");
  // The repaired file holds floats of the file unit (mm): a few 1e-6 cm.
  EXPECT_NEAR(e["dpos_cm"].get<double>(), s["dpos_cm"].get<double>(), 1e-4);
  for (const char* bucket : {"short", "medium", "long"})
    if (e["buckets"][bucket]["samples"] != 0)
      EXPECT_NEAR(e["buckets"][bucket]["dpos_cm"].get<double>(), s["buckets"][bucket]["dpos_cm"].get<double>(), 1e-4)
          << bucket;
  EXPECT_EQ(e["unrepaired"], s["unrepaired"]);
  EXPECT_EQ(e["clean_moved"], s["clean_moved"]);
  // The repaired positions' float rounding moves the scoring solve by thousandths of a degree.
  EXPECT_NEAR(e["drot_deg"].get<double>(), s["drot_deg"].get<double>(), 0.01);
  expect_same_scores(row(eval, "original"), row(score, "original"), 1e-9);
}

TEST(CliScoreSlow, RepairOutputScoresAsEvalsRow) {
  TempDir tmp;
  const auto clean = synth_take(tmp);
  const auto subject = tmp / "subject.json";
  const auto r = run_cli("calibrate --markers " + quoted(clean) + " --template cmu41 -o " + quoted(subject));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_repair_scores_like_eval(clean, subject, tmp);
}

TEST(CliScoreSlow, RepairOutputScoresAsEvalsRowOnHdm05) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto dir = testing::data_file("takes/hdm05-dg");
  const auto clean = dir / "HDM_dg_06-03_03_120.c3d";
  const auto subject = tmp / "dg.json";
  const auto r = run_cli("calibrate --markers " + quoted(clean) + " --motion " + quoted(dir / "HDM_dg_06-03_03_120.amc") +
                         " --skeleton " + quoted(dir / "HDM_dg.asf") + " -o " + quoted(subject));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_repair_scores_like_eval(clean, subject, tmp);
}

TEST(CliScore, FilesOfAnotherTakeAreClearErrors) {
  TempDir tmp;
  const auto clean = synth_take(tmp);
  corrupt(clean, tmp / "b1.c3d", tmp / "t1.json", 1, "default");
  corrupt(clean, tmp / "b2.c3d", tmp / "t2.json", 2, "default");
  const std::string base = "score --clean " + quoted(clean) + " --template cmu41 --truth " + quoted(tmp / "t1.json");
  // Another frame count.
  const auto shorter = synth_take(tmp, "short.c3d", 200);
  auto r = run_cli(base + " --repaired " + quoted(shorter));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(shorter.string() + ": 200 frames where the clean take"), std::string::npos) << r.err;
  // A marker renamed: missing on one side, extra on the other.
  MarkerTake take = c3d::to_marker_take(c3d::read(tmp / "b1.c3d"));
  const std::string first = take.labels[0];
  take.labels[0] = "NOPE";
  c3d::write(tmp / "renamed.c3d", c3d::from_marker_take(take));
  r = run_cli(base + " --repaired " + quoted(tmp / "renamed.c3d"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("renamed.c3d: " + std::to_string(take.num_markers()) + " markers"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("missing " + first), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(": NOPE"), std::string::npos) << r.err;
  // A marker fewer.
  std::vector<int> all_but_last(static_cast<std::size_t>(take.num_markers() - 1));
  for (std::size_t k = 0; k < all_but_last.size(); ++k) all_but_last[k] = static_cast<int>(k);
  take.labels[0] = first;
  MarkerTake fewer = select_columns(take, all_but_last);
  fewer.source_points.clear();
  c3d::write(tmp / "fewer.c3d", c3d::from_marker_take(fewer));
  r = run_cli(base + " --repaired " + quoted(tmp / "fewer.c3d"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("fewer.c3d: " + std::to_string(take.num_markers() - 1) + " markers where"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("missing " + take.labels.back()), std::string::npos) << r.err;
  // The broken take of another seed.
  r = run_cli(base + " --broken " + quoted(tmp / "b2.c3d") + " --repaired " + quoted(tmp / "b1.c3d"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("b2.c3d: marker"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("not the broken take of"), std::string::npos) << r.err;
  // One file for two truths; --broken not one per --truth.
  r = run_cli(base + " --truth " + quoted(tmp / "t2.json") + " --repaired ours=" + quoted(tmp / "b1.c3d"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("row \"ours\" has 1 --repaired file for 2 --truth"), std::string::npos) << r.err;
  r = run_cli(base + " --truth " + quoted(tmp / "t2.json") + " --broken " + quoted(tmp / "b1.c3d") +
              " --repaired " + quoted(tmp / "b1.c3d") + " --repaired " + quoted(tmp / "b2.c3d"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("1 --broken for 2 --truth"), std::string::npos) << r.err;
  // A truth of another take.
  r = run_cli("score --clean " + quoted(shorter) + " --template cmu41 --truth " + quoted(tmp / "t1.json") +
              " --repaired " + quoted(shorter));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("t1.json: a truth of 240 frames where the clean take"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace kinrepair
