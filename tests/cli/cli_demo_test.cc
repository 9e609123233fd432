// kinrepair demo: every file written, the repair beats the broken take and a linear fill.
#include <string>
#include <regex>

#include <gtest/gtest.h>

#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/synth/template_motion.h"
#include "kinrepair/calibrate/template.h"
#include "test_support.h"

namespace kinrepair {
namespace {

double score_of(const std::string& out, const std::string& row) {
  const std::regex re(row + R"(\s+dpos\s+([0-9.]+) cm)");
  std::smatch m;
  if (!std::regex_search(out, m, re)) return -1;
  return std::stod(m[1]);
}

TEST(CliDemoSlow, MakesBreaksRepairsAndScores) {
  testing::TempDir dir;
  const auto r = testing::run_cli("demo --out-dir " + testing::quoted(dir / "d") + " --frames 900 --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"clean.c3d", "broken.c3d", "truth.json", "repaired.c3d", "repaired.bvh", "repaired.glb", "report.json",
                        "report.html"})
    EXPECT_TRUE(std::filesystem::exists(dir / "d" / f)) << f;
  const double broken = score_of(r.out, "broken take"), linear = score_of(r.out, "linear fill"),
               ours = score_of(r.out, "kinrepair repair");
  ASSERT_GT(broken, 0) << r.out;
  ASSERT_GT(ours, 0) << r.out;
  EXPECT_LT(ours, linear) << r.out;
  EXPECT_LT(ours, 0.5 * broken) << r.out;
  // The repaired take has no gaps left, and the truth file reads back.
  const MarkerTake rep = c3d::to_marker_take(c3d::read(dir / "d" / "repaired.c3d"));
  for (int m = 0; m < rep.num_markers(); ++m) EXPECT_EQ(rep.missing_frames(m), 0);
  EXPECT_GT(read_truth(dir / "d" / "truth.json").intervals.size(), 0u);
}

TEST(CliDemoSlow, TheDefaultDemoKeepsTheReadmesAccuracy) {
  // The quick start's demo (2400 frames) is a fixed, deterministic take: its score is a regression check
  // on the whole pipeline. The README quotes 0.38 cm and 0.00 % of the good samples moved; a change that
  // lets, say, far neighbours' rigid fills through on it, or replaces seen samples without evidence
  // again (0.59 cm, 0.19 %), fails here.
  testing::TempDir dir;
  const auto r = testing::run_cli("demo --out-dir " + testing::quoted(dir / "d") + " --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const double ours = score_of(r.out, "kinrepair repair");
  ASSERT_GT(ours, 0) << r.out;
  EXPECT_LT(ours, 0.45) << r.out;
  // "the repair moved 3 of the 90716 samples that were not broken by more than 5 mm (0.00 %, ...)"
  const auto at = r.out.find("the repair moved ");
  ASSERT_NE(at, std::string::npos) << r.out;
  const long moved = std::stol(r.out.substr(at + 17));
  EXPECT_LE(moved, 90) << r.out;  // 0.1 % of the good samples
}

TEST(TemplateMotion, DeterministicWithinLimitsAndWalking) {
  const Subject s = load_template("cmu41");
  synth::TemplateMotionOptions o;
  o.frames = 240;
  const Motion a = synth::make_template_motion(s, o), b = synth::make_template_motion(s, o);
  EXPECT_EQ(a.values, b.values);
  for (int f = 0; f < a.num_frames; ++f)
    for (int c = 0; c < a.num_channels; ++c) {
      const auto& l = s.skeleton.channel_limit(c);
      EXPECT_GE(a.at(f, c), l.lo);
      EXPECT_LE(a.at(f, c), l.hi);
    }
  // Two seconds at 1.2 m/s: the root's forward channel covers 2.4 m.
  const int tz = s.skeleton.joint(0).first_channel + 2;
  ASSERT_EQ(s.skeleton.channel_dof(tz), Dof::kTz);
  EXPECT_NEAR((a.at(239, tz) - a.at(0, tz)) * s.lab.scale, 1.2 * 239 / 120.0, 1e-9);
  o.frames = 0;
  EXPECT_THROW(synth::make_template_motion(s, o), Error);
}

}  // namespace
}  // namespace kinrepair
