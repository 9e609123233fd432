// End-to-end tests of the automatic subject in the CLI: `calibrate --auto` writes a subject that `solve
// --subject` takes, `repair` falls back to it for a marker set no template knows (or with --auto-subject),
// and a take without structure is refused with the reason, writing nothing.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/subject/subject.h"
#include "kinrepair/synth/template_motion.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using testing::data_file;
using testing::quoted;
using testing::run_cli;
using testing::TempDir;

// The cmu41 template walking (600 frames, 0.3 mm noise) with its labels renamed M01..M41: a marker
// set that no built-in template knows.
std::filesystem::path unknown_marker_set_take(const TempDir& tmp) {
  const Subject s = load_template("cmu41");
  synth::TemplateMotionOptions o;
  o.frames = 600;
  MarkerTake take = synth::make_template_take(s, synth::make_template_motion(s, o), 0.0003, 3);
  for (std::size_t i = 0; i < take.labels.size(); ++i) take.labels[i] = (i < 9 ? "M0" : "M") + std::to_string(i + 1);
  const auto path = tmp / "unknown.c3d";
  c3d::write(path, c3d::from_marker_take(take));
  return path;
}

TEST(CliAutoSubject, CalibrateAutoWritesASubjectThatSolveTakes) {
  TempDir tmp;
  const auto take = unknown_marker_set_take(tmp);
  auto r = run_cli("calibrate --markers " + quoted(take) + " --auto -o " + quoted(tmp / "auto.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("automatic subject:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("segment"), std::string::npos) << r.out;
  const Subject s = read_subject(tmp / "auto.json");
  EXPECT_EQ(s.layout.num_markers(), 41);
  EXPECT_GE(s.skeleton.num_joints(), 5);
  EXPECT_NE(s.layout.find("M01"), -1);
  r = run_cli("solve " + quoted(take) + " --subject " + quoted(tmp / "auto.json") + " -o " + quoted(tmp / "out.bvh"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(tmp / "out.bvh"));
}

TEST(CliAutoSubject, RepairFallsBackToTheAutomaticSubjectAndKeepsEveryPoint) {
  TempDir tmp;
  const auto take = unknown_marker_set_take(tmp);
  const auto r = run_cli("repair " + quoted(take) + " -o " + quoted(tmp / "out.c3d"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string all = r.out + r.err;
  EXPECT_NE(all.find("automatic subject from the take"), std::string::npos) << all;
  const c3d::C3dFile in = c3d::read(take), out = c3d::read(tmp / "out.c3d");
  EXPECT_EQ(out.point_labels(), in.point_labels());
  EXPECT_EQ(out.points.points, in.points.points);
  EXPECT_EQ(out.points.frames, in.points.frames);
}

TEST(CliAutoSubject, CalibrateAutoWithoutStructureFailsAndWritesNothing) {
  TempDir tmp;
  // Three markers, each moving on its own.
  MarkerTake take(300, 3);
  take.rate = 100;
  take.labels = {"A", "B", "C"};
  for (int f = 0; f < 300; ++f)
    for (int m = 0; m < 3; ++m) {
      const double t = 0.01 * f * (1.0 + 0.6 * m);
      take.set(f, m, Eigen::Vector3d(0.5 * m + 0.3 * std::sin(t), 0.2 * std::cos(1.7 * t + m), 1.0 + 0.25 * std::sin(2.9 * t)));
    }
  c3d::write(tmp / "loose.c3d", c3d::from_marker_take(take));
  const auto r = run_cli("calibrate --markers " + quoted(tmp / "loose.c3d") + " --auto -o " + quoted(tmp / "s.json"));
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.err.find("no rigid group of 3 markers"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(tmp / "s.json"));
}

TEST(CliAutoSubjectSlow, RepairWalkingHybridWithAutoSubject) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto take = data_file("c3d/c3dorg-sample26/Walking_Hybrid_1_1.c3d");
  const auto r = run_cli("repair " + quoted(take) + " --auto-subject -o " + quoted(tmp / "out.c3d"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string all = r.out + r.err;
  EXPECT_NE(all.find("automatic subject from the take"), std::string::npos) << all;
  const c3d::C3dFile in = c3d::read(take), out = c3d::read(tmp / "out.c3d");
  EXPECT_EQ(out.point_labels(), in.point_labels());
  EXPECT_EQ(out.points.points, in.points.points);
  EXPECT_EQ(out.points.frames, in.points.frames);
}

}  // namespace
}  // namespace kinrepair
