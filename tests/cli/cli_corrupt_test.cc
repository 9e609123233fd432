// End-to-end tests of `kinrepair corrupt`: exit codes, files, the input untouched, determinism.
#include <gtest/gtest.h>

#include <filesystem>

#include "kinrepair/core/file_io.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/io/c3d.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using testing::quoted;
using testing::run_cli;
using testing::TempDir;

std::filesystem::path synth_take(const TempDir& tmp) {
  const auto path = tmp / "clean.c3d";
  const auto r = run_cli("synth -o " + quoted(path) + " --frames 600 --gaps 0");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return path;
}

TEST(CliCorrupt, WritesTheCorruptedTakeAndItsTruth) {
  TempDir tmp;
  const auto clean = synth_take(tmp);
  const std::string before = read_file(clean);
  const auto out = tmp / "broken.c3d", truth = tmp / "truth.json";
  const auto r = run_cli("corrupt " + quoted(clean) + " -o " + quoted(out) + " --truth " + quoted(truth) +
                         " --seed 3 --profile default");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(clean), before);
  const Truth t = read_truth(truth);
  EXPECT_EQ(t.seed, 3u);
  EXPECT_EQ(t.profile, "default");
  EXPECT_FALSE(t.intervals.empty());
  // The written take is the clean one with exactly the truth's gaps removed.
  const MarkerTake a = c3d::to_marker_take(c3d::read(clean)), b = c3d::to_marker_take(c3d::read(out));
  ASSERT_EQ(b.num_frames(), a.num_frames());
  ASSERT_EQ(b.labels, a.labels);
  const std::vector<int> map = interval_index_map(t.intervals, a.num_frames(), a.num_markers());
  for (int f = 0; f < a.num_frames(); ++f)
    for (int m = 0; m < a.num_markers(); ++m) {
      const int i = map[static_cast<std::size_t>(f) * a.num_markers() + m];
      const bool gap = i > 0 && t.intervals[i - 1].kind == CorruptionKind::kGap;
      EXPECT_EQ(b.valid(f, m), a.valid(f, m) && !gap);
    }
  // Same seed, same bytes; another seed, other bytes.
  const auto again = tmp / "again.c3d", other = tmp / "other.c3d";
  ASSERT_EQ(run_cli("corrupt " + quoted(clean) + " -o " + quoted(again) + " --truth " + quoted(tmp / "t2.json") +
                    " --seed 3")
                .exit_code,
            0);
  EXPECT_EQ(read_file(again), read_file(out));
  EXPECT_EQ(read_file(tmp / "t2.json"), read_file(truth));
  ASSERT_EQ(run_cli("corrupt " + quoted(clean) + " -o " + quoted(other) + " --truth " + quoted(tmp / "t3.json") +
                    " --seed 4")
                .exit_code,
            0);
  EXPECT_NE(read_file(other), read_file(out));
}

TEST(CliCorrupt, RefusesToOverwriteTheInputAndBadArguments) {
  TempDir tmp;
  const auto clean = synth_take(tmp);
  const std::string before = read_file(clean);
  auto r = run_cli("corrupt " + quoted(clean) + " -o " + quoted(clean) + " --truth " + quoted(tmp / "t.json") +
                   " --seed 1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("error"), std::string::npos) << r.err;
  EXPECT_EQ(read_file(clean), before);
  r = run_cli("corrupt " + quoted(clean) + " -o " + quoted(tmp / "b.c3d") + " --truth " + quoted(clean) + " --seed 1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(read_file(clean), before);
  r = run_cli("corrupt " + quoted(clean) + " -o " + quoted(tmp / "b.c3d") + " --truth " + quoted(tmp / "t.json") +
              " --seed 1 --profile nope");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("unknown corruption profile"), std::string::npos) << r.err;
  r = run_cli("corrupt " + quoted(clean) + " -o " + quoted(tmp / "b.c3d") + " --truth " + quoted(tmp / "t.json"));
  EXPECT_NE(r.exit_code, 0);  // --seed is required
  EXPECT_FALSE(std::filesystem::exists(tmp / "b.c3d"));
  r = run_cli("corrupt " + quoted(tmp / "missing.c3d") + " -o " + quoted(tmp / "b.c3d") + " --truth " +
              quoted(tmp / "t.json") + " --seed 1");
  EXPECT_EQ(r.exit_code, 1);
}

TEST(CliCorrupt, RealGapPatternsFromTheDataFolder) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto clean = synth_take(tmp);
  const auto r = run_cli("corrupt " + quoted(clean) + " -o " + quoted(tmp / "b.c3d") + " --truth " +
                         quoted(tmp / "t.json") + " --seed 2 --profile gaps --patterns " +
                         quoted(testing::data_dir()));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  bool transplanted = false;
  for (const CorruptedInterval& iv : read_truth(tmp / "t.json").intervals)
    transplanted |= iv.source.rfind("transplant:", 0) == 0;
  EXPECT_TRUE(transplanted);
}

}  // namespace
}  // namespace kinrepair
