// kinrepair repair on real files: outputs, what is kept, what is refused.
#include <cstdlib>
#include <cstring>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "kinrepair/core/file_io.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/repair/reference.h"
#include "kinrepair/repair/repair.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using testing::data_file;
using testing::quoted;
using testing::run_cli;

TEST(CliRepairSlow, RepairsARealTakeKeepingEverythingElse) {
  KINREPAIR_REQUIRE_DATA();
  testing::TempDir dir;
  const auto in = data_file("takes/cmu-01_01/01_01.c3d");
  const std::string before = read_file(in);
  const auto r = run_cli("repair " + quoted(in) + " --template cmu41 -o " + quoted(dir / "out.c3d") + " --bvh " +
                         quoted(dir / "out.bvh") + " --json " + quoted(dir / "out.json") + " --report " + quoted(dir / "out.html") + " --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("intervals"), std::string::npos) << r.out;
  EXPECT_EQ(read_file(in), before);  // input untouched

  const c3d::C3dFile a = c3d::read(in), b = c3d::read(dir / "out.c3d");
  // Every group and parameter of the input is there, analog data identical, events kept.
  for (const auto& g : a.groups) {
    for (const auto& p : g.parameters) EXPECT_NE(b.find(g.name, p.name), nullptr) << g.name << ":" << p.name;
  }
  EXPECT_EQ(a.analog.raw, b.analog.raw);
  EXPECT_EQ(a.events.size(), b.events.size());
  // Layout markers have no gaps left; filled samples carry residual 0 (the C3D "interpolated"), and a
  // seen sample an interval only spans (a good frame between two merged runs) is the input's, residual
  // and all.
  const MarkerTake ta = c3d::to_marker_take(a), tb = c3d::to_marker_take(b);
  const auto report = nlohmann::json::parse(read_file(dir / "out.json"));
  EXPECT_EQ(report["format"], "kinrepair-repair-report");
  ASSERT_GT(report["intervals"].size(), 0u);
  // RBAC's 30-frame gap is refilled from the reference solved again.
  EXPECT_EQ(report["summary"]["refill_passes"].get<int>(), 1);
  for (const auto& iv : report["intervals"]) {
    const int m = tb.find_marker(iv["marker"].get<std::string>());
    ASSERT_GE(m, 0);
    for (int f = iv["first"].get<int>(); f <= iv["last"].get<int>(); ++f) {
      ASSERT_TRUE(tb.valid(f, m));
      const std::size_t i = static_cast<std::size_t>(f) * b.points.points + m;
      if (b.points.residual[i] == 0.0f) continue;
      EXPECT_EQ(b.points.residual[i], a.points.residual[i]) << iv["marker"] << " frame " << f;
      EXPECT_EQ(tb.position(f, m), ta.position(f, m)) << iv["marker"] << " frame " << f;
    }
  }
  // Samples outside the intervals are the input's (to float precision of the file units).
  int kept = 0;
  for (int f = 0; f < ta.num_frames(); f += 7)
    for (int m = 0; m < ta.num_markers(); ++m)
      if (ta.valid(f, m) && b.points.residual[static_cast<std::size_t>(f) * b.points.points + m] != 0.0f) {
        EXPECT_LT((ta.position(f, m) - tb.position(f, m)).norm(), 1e-6);
        ++kept;
      }
  EXPECT_GT(kept, 1000);
  // Byte level. Every sample outside the repaired intervals is the input's 16 bytes: coordinates
  // and residual word (CMU's gaps say -32748 there, not -1). Every header word is the input's (word
  // 10 says 1 without analog data; the data start stays at block 13).
  const std::string after = read_file(dir / "out.c3d");
  auto word = [](const std::string& s, int w) {
    return static_cast<int>(static_cast<unsigned char>(s[2 * w]) | (static_cast<unsigned char>(s[2 * w + 1]) << 8));
  };
  for (int w = 0; w < 256; ++w) EXPECT_EQ(word(after, w), word(before, w)) << "header word " << w + 1;
  EXPECT_EQ(word(after, 8), b.find("POINT", "DATA_START")->as_int());
  ASSERT_EQ(a.analog.channels, 0);
  ASSERT_EQ(b.points.points, a.points.points);
  const std::size_t points = static_cast<std::size_t>(a.points.points);
  std::vector<char> repaired(static_cast<std::size_t>(a.points.frames) * points, 0);
  for (const auto& iv : report["intervals"]) {
    const int m = tb.find_marker(iv["marker"].get<std::string>());
    for (int f = iv["first"].get<int>(); f <= iv["last"].get<int>(); ++f) repaired[f * points + m] = 1;
  }
  const std::size_t in_data = (static_cast<std::size_t>(word(before, 8)) - 1) * 512,
                    out_data = (static_cast<std::size_t>(word(after, 8)) - 1) * 512;
  ASSERT_GE(before.size(), in_data + 16 * repaired.size());
  ASSERT_GE(after.size(), out_data + 16 * repaired.size());
  std::size_t outside = 0, differ = 0, odd_gaps = 0;
  for (std::size_t i = 0; i < repaired.size(); ++i) {
    if (repaired[i]) continue;
    ++outside;
    if (before.compare(in_data + 16 * i, 16, after, out_data + 16 * i, 16) != 0) ++differ;
    float w4 = 0.0f;
    std::memcpy(&w4, &after[out_data + 16 * i + 12], 4);
    if (w4 == -32748.0f) ++odd_gaps;
  }
  EXPECT_EQ(differ, 0u) << "of " << outside << " samples outside the intervals";
  EXPECT_GT(outside, 100000u);
  EXPECT_GT(odd_gaps, 0u);  // the take's gaps outside the layout keep their -32748
  EXPECT_TRUE(std::filesystem::exists(dir / "out.bvh"));
  // The HTML report is one self-contained page naming the take.
  const std::string html = read_file(dir / "out.html");
  EXPECT_NE(html.find("01_01.c3d"), std::string::npos);
  EXPECT_EQ(html.find("<script src=\"http"), std::string::npos);
}

// A long take's sample blocks are read again from the input for writing instead of held through the
// repair (forced here on a short take with 38 analog channels at 1000 Hz): the same file comes out.
TEST(CliRepairSlow, SampleBlocksReadAgainForWritingGiveTheSameFile) {
  KINREPAIR_REQUIRE_DATA();
  testing::TempDir dir;
  const auto in = data_file("c3d/btk/PiG/PiG_Motion-FlatFoot-Full.c3d");
  auto r = run_cli("repair " + quoted(in) + " -o " + quoted(dir / "held.c3d") + " --threads 2 -q");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ::setenv("KINREPAIR_TEST_REREAD_SAMPLES", "1", 1);
  r = run_cli("repair " + quoted(in) + " -o " + quoted(dir / "reread.c3d") + " --threads 2 -q");
  ::unsetenv("KINREPAIR_TEST_REREAD_SAMPLES");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(dir / "held.c3d"), read_file(dir / "reread.c3d"));
  const c3d::C3dFile a = c3d::read(in), b = c3d::read(dir / "reread.c3d");
  ASSERT_GT(a.analog.raw.size(), 0u);
  EXPECT_EQ(a.analog.raw, b.analog.raw);
}

TEST(CliRepair, RefusesToOverwriteTheInputAndExplainsBadInput) {
  testing::TempDir dir;
  ASSERT_EQ(run_cli("synth -o " + quoted(dir / "walk.c3d") + " --frames 200").exit_code, 0);
  const std::string before = read_file(dir / "walk.c3d");
  auto r = run_cli("repair " + quoted(dir / "walk.c3d") + " --template cmu41 -o " + quoted(dir / "walk.c3d"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("overwrite the input"), std::string::npos) << r.err;
  EXPECT_EQ(read_file(dir / "walk.c3d"), before);
  // Truncated take: a clear message, no output file.
  write_file_atomically(dir / "cut.c3d", before.substr(0, before.size() / 3));
  r = run_cli("repair " + quoted(dir / "cut.c3d") + " --template cmu41 -o " + quoted(dir / "out.c3d"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("cut.c3d"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("truncated"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "out.c3d"));
  r = run_cli("repair " + quoted(dir / "cut.c3d") + " --template cmu41 --allow-truncated -o " + quoted(dir / "out.c3d"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "out.c3d"));
  // A subject file that is not one.
  write_file_atomically(dir / "s.json", "{\"format\": \"something-else\"}");
  r = run_cli("repair " + quoted(dir / "walk.c3d") + " --subject " + quoted(dir / "s.json") + " -o " +
              quoted(dir / "out.c3d"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("s.json"), std::string::npos) << r.err;
  // Several takes need --out-dir; no output option at all is an error.
  r = run_cli("repair " + quoted(dir / "walk.c3d") + " " + quoted(dir / "walk.c3d") + " -o " + quoted(dir / "x.c3d"));
  EXPECT_EQ(r.exit_code, 1);
  r = run_cli("repair " + quoted(dir / "walk.c3d"));
  EXPECT_EQ(r.exit_code, 1);
}

// Four repairs with a calibration each: a "Slow" suite (skipped under the sanitizers, scripts/test.sh).
TEST(CliRepairSlow, TheReferenceIsChosenWithReferenceAndNamedInTheReport) {
  testing::TempDir dir;
  ASSERT_EQ(run_cli("synth -o " + quoted(dir / "walk.c3d") + " --frames 240").exit_code, 0);
  auto reference_of = [&](const std::string& extra) {
    const auto r = run_cli("repair " + quoted(dir / "walk.c3d") + " --template cmu41 -o " + quoted(dir / "out.c3d") +
                           " --json " + quoted(dir / "out.json") + " --threads 2" + extra);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json report = nlohmann::json::parse(read_file(dir / "out.json"));
    const nlohmann::json& settings = report["settings"];
    // The robust solve's own settings are listed only when it was the reference (the library defaults).
    const std::string name = settings["reference"].get<std::string>();
    EXPECT_EQ(settings.contains("robust"), name == "robust-solve") << settings.dump();
    if (settings.contains("robust")) {
      const RobustSolveOptions defaults;
      EXPECT_EQ(settings["robust"]["prior_weight"].get<double>(), defaults.prior_weight);
      EXPECT_EQ(settings["robust"]["prior_trunk_min_markers"].get<int>(), defaults.prior_trunk_min_markers);
      EXPECT_EQ(settings["robust"]["hidden_fill_max_s"].get<double>(), defaults.hidden_fill_max_s);
      EXPECT_EQ(settings["robust"]["hidden_fill_min_own_markers"].get<int>(), defaults.hidden_fill_min_own_markers);
      EXPECT_EQ(settings["robust"]["hidden_fill_max_error_m"].get<double>(), defaults.hidden_fill_max_error_m);
      EXPECT_EQ(settings["robust"]["hidden_fill_pca"].get<bool>(), defaults.hidden_fill_pca);
      EXPECT_EQ(settings["robust"]["hidden_fill_pca_window_lengths"].get<int>(), defaults.hidden_fill_pca_window_lengths);
      EXPECT_EQ(settings["robust"]["hidden_fill_pca_window_frames"].get<int>(), defaults.hidden_fill_pca_window_frames);
      EXPECT_EQ(settings["robust"]["hidden_fill_spline_good_m"].get<double>(), defaults.hidden_fill_spline_good_m);
      EXPECT_EQ(settings["robust"]["jump_m"].get<double>(), defaults.outliers.jump_m);
      EXPECT_EQ(settings["robust"]["loss_scale_m"].get<double>(), defaults.solve.loss_scale);
    }
    EXPECT_EQ(settings["donor_check_m"].get<double>(), IntervalFillOptions{}.donor_check_m);
    EXPECT_EQ(settings["limb_check_search"].get<int>(), IntervalFillOptions{}.limb_check_search);
    EXPECT_EQ(settings["limb_check_any_view_max_s"].get<double>(), IntervalFillOptions{}.limb_check_any_view_max_s);
    EXPECT_EQ(settings["limb_check_pca_factor"].get<double>(), IntervalFillOptions{}.limb_check_pca_factor);
    EXPECT_EQ(settings["pose_offset_ridge"].get<double>(), IntervalFillOptions{}.pose_offset_ridge);
    EXPECT_EQ(settings["pose_offset_reach"].get<int>(), IntervalFillOptions{}.pose_offset_reach);
    const bool no_refill = extra.find("--refill-passes 0") != std::string::npos;
    EXPECT_EQ(settings["refill_passes"].get<int>(), no_refill ? 0 : RepairOptions{}.refill_passes);
    if (no_refill) EXPECT_EQ(report["summary"]["refill_passes"].get<int>(), 0);
    EXPECT_EQ(settings["refill_min_frames"].get<int>(), RepairOptions{}.refill_min_frames);
    EXPECT_EQ(settings["refill_tolerance"].get<double>(), RepairOptions{}.refill_tolerance);
    // The refill needs the reference's channels, which the network does not give.
    if (name == "neural") EXPECT_EQ(report["summary"]["refill_passes"].get<int>(), 0);
    EXPECT_TRUE(report["summary"]["seconds"]["refill_solve"].is_number());
    EXPECT_EQ(settings["donor_check_max_deviation_m"].get<double>(), IntervalFillOptions{}.donor_check_max_deviation_m);
    EXPECT_EQ(settings["blend_in_joint_frame"].get<bool>(), IntervalFillOptions{}.blend_in_joint_frame);
    EXPECT_EQ(settings["donor_check_max_spread_m"].get<double>(), IntervalFillOptions{}.donor_check_max_spread_m);
    EXPECT_EQ(settings["donor_check_min_validation_frames"].get<int>(), IntervalFillOptions{}.donor_check_min_validation_frames);
    EXPECT_EQ(settings["donor_check_short_span_max_distance_m"].get<double>(),
              IntervalFillOptions{}.donor_check_short_span_max_distance_m);
    return name;
  };
  EXPECT_EQ(reference_of(""), "robust-solve");
  EXPECT_EQ(reference_of(" --reference robust-solve"), "robust-solve");
  EXPECT_EQ(reference_of(" --refill-passes 0"), "robust-solve");
  // The shipped cmu41 model fits a cmu41 subject.
  EXPECT_EQ(reference_of(" --reference neural"), "neural");
  EXPECT_EQ(reference_of(" --reference auto"), "neural");
  const auto bad = run_cli("repair " + quoted(dir / "walk.c3d") + " --template cmu41 -o " + quoted(dir / "x.c3d") +
                           " --reference magic");
  EXPECT_NE(bad.exit_code, 0);
}

TEST(CliRepairSlow, ManyTakesInParallelOneLineEach) {
  KINREPAIR_REQUIRE_DATA();
  testing::TempDir dir;
  const auto a = data_file("takes/cmu-01_01/01_01.c3d");
  const auto b = data_file("takes/cmu-135_02/135_02.c3d");
  const auto r = run_cli("repair " + quoted(a) + " " + quoted(b) + " --template cmu41 --out-dir " + quoted(dir / "out"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("01_01.c3d:"), std::string::npos);
  EXPECT_NE(r.out.find("135_02.c3d:"), std::string::npos);
  for (const char* f : {"01_01.c3d", "01_01.bvh", "01_01.json", "01_01.html", "135_02.c3d", "135_02.json"})
    EXPECT_TRUE(std::filesystem::exists(dir / "out" / f)) << f;
}

}  // namespace
}  // namespace kinrepair
