// End-to-end tests of `kinrepair eval`: the table, the JSON, errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "kinrepair/core/file_io.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using testing::quoted;
using testing::run_cli;
using testing::TempDir;

std::filesystem::path synth_take(const TempDir& tmp) {
  const auto path = tmp / "clean.c3d";
  const auto r = run_cli("synth -o " + quoted(path) + " --frames 240 --gaps 0");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return path;
}

TEST(CliEvalSlow, PrintsTheTableAndWritesJson) {
  TempDir tmp;
  const auto clean = synth_take(tmp);
  const std::string before = read_file(clean);
  const auto json = tmp / "scores.json", md = tmp / "tables.md";
  const auto r = run_cli("eval --clean " + quoted(clean) + " --template cmu41 --methods original,ordinary-solve,linear" +
                         " --seeds 1-2 --profile gaps --threads 2 --json " + quoted(json) + " --markdown " + quoted(md));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(clean), before);
  EXPECT_NE(r.out.find("| ordinary-solve |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Δpos"), std::string::npos);
  const nlohmann::json j = nlohmann::json::parse(read_file(json));
  ASSERT_EQ(j["rows"].size(), 3u);
  EXPECT_EQ(j["rows"][0]["method"], "original");
  EXPECT_EQ(j["rows"][2]["method"], "linear");
  for (const auto& row : j["rows"]) {
    EXPECT_TRUE(row["dpos_cm"].is_number());
    EXPECT_TRUE(row["drot_deg"].is_number());
    EXPECT_TRUE(row["seconds"].is_number());
    EXPECT_TRUE(row["buckets"].contains("short"));
    EXPECT_TRUE(row["kinds"].contains("gap"));
  }
  EXPECT_EQ(j["seeds"], nlohmann::json::array({1, 2}));
  EXPECT_EQ(j["profile"], "gaps");
  // The markdown tables carry no timings: a rerun writes the same bytes.
  const std::string first = read_file(md);
  std::filesystem::remove(md);
  ASSERT_EQ(run_cli("eval --clean " + quoted(clean) + " --template cmu41 --methods original,ordinary-solve,linear" +
                    " --seeds 1-2 --profile gaps --threads 1 --markdown " + quoted(md))
                .exit_code,
            0);
  EXPECT_EQ(read_file(md), first);
}

TEST(CliEval, BadArgumentsAreClearErrors) {
  TempDir tmp;
  const auto clean = synth_take(tmp);
  const std::string base = "eval --clean " + quoted(clean) + " --template cmu41 --methods original";
  auto r = run_cli(base + " --seeds 5-1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--seeds"), std::string::npos) << r.err;
  r = run_cli(base + " --seeds x");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--seeds"), std::string::npos) << r.err;
  r = run_cli("eval --clean " + quoted(clean) + " --template cmu41 --methods linear,nope --seeds 1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("unknown method \"nope\""), std::string::npos) << r.err;
  r = run_cli(base + " --seeds 1 --profile nope");
  EXPECT_EQ(r.exit_code, 1);
  // No subject: the clean take's own, chosen as repair chooses it, and said in one note.
  r = run_cli("eval --clean " + quoted(clean) + " --methods original --seeds 1");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("calibrated from the take with the built-in template cmu41"), std::string::npos) << r.err;
  r = run_cli("eval --clean " + quoted(clean) + " --auto-subject --methods original --seeds 1");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("automatic subject from the take"), std::string::npos) << r.err;
  r = run_cli(base + " --seeds 1 --json " + quoted(clean));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(read_file(tmp / "clean.c3d").size() > 0, true);
}

}  // namespace
}  // namespace kinrepair
