// End-to-end tests of `kinrepair calibrate` and `kinrepair solve`: exit codes, messages, files written.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "kinrepair/calibrate/from_motion.h"
#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/file_io.h"
#include "kinrepair/io/bvh.h"
#include "kinrepair/io/trc.h"
#include "kinrepair/skeleton/forward_kinematics.h"
#include "kinrepair/subject/skinning.h"
#include "kinrepair/templates/builtin.h"
#include "test_support.h"

namespace kinrepair {
namespace {

using testing::data_file;
using testing::run_cli;
using testing::quoted;
using testing::TempDir;


// The first `frames` frames of a real take as a TRC, so that CLI tests stay fast.
std::filesystem::path short_take(const TempDir& tmp, const std::string& c3d, int frames,
                                 const std::vector<std::string>& drop = {}) {
  const MarkerTake full = read_marker_take(data_file(c3d));
  std::vector<int> keep;
  for (int m = 0; m < full.num_markers(); ++m)
    if (std::find(drop.begin(), drop.end(), std::string(strip_subject_prefix(full.labels[m]))) == drop.end())
      keep.push_back(m);
  MarkerTake t(frames, static_cast<int>(keep.size()));
  t.rate = full.rate;
  t.labels.clear();
  for (std::size_t k = 0; k < keep.size(); ++k) t.labels.push_back(full.labels[keep[k]]);
  for (int f = 0; f < frames; ++f)
    for (std::size_t k = 0; k < keep.size(); ++k)
      if (full.valid(f, keep[k])) t.set(f, static_cast<int>(k), full.position(f, keep[k]));
  const auto path = tmp / "take.trc";
  trc::write(path, trc::from_marker_take(t));
  return path;
}

// A subject calibrated (library call) from the first 600 frames of 135_02 and its AMC, written to
// `tmp`: the same kind of subject as the cmu41 template, without needing it embedded.
std::filesystem::path calibrated_subject(const TempDir& tmp) {
  const auto dir = data_file("takes/cmu-135_02");
  const MarkerTake full = read_marker_take(dir / "135_02.c3d");
  SkeletonMotion sm = read_skeleton_motion(dir / "135_02.amc", dir / "135.asf");
  sm.motion.num_frames = 600;
  sm.motion.values.resize(static_cast<std::size_t>(600) * sm.motion.num_channels);
  CalibrateOptions o;
  o.frame_offset = 0;
  const Calibration cal = calibrate_from_motion(full, sm.skeleton, sm.motion, o);
  const auto path = tmp / "subject.json";
  write_subject(path, cal.subject);
  return path;
}

TEST(CliSolve, SolveWritesBvhAndStatsConsistentWithTheBvh) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto take_path = short_take(tmp, "takes/cmu-135_02/135_02.c3d", 120);
  const auto subject_path = calibrated_subject(tmp);
  const auto r = run_cli("solve " + quoted(take_path) + " --subject " + quoted(subject_path) + " -o " +
                         quoted(tmp / "out.bvh") + " --json " + quoted(tmp / "stats.json") + " --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("120 frames, marker RMS"), std::string::npos) << r.out;
  const auto stats = nlohmann::json::parse(read_file(tmp / "stats.json"));
  const auto& s = stats["summary"];
  for (const char* key : {"marker_rms", "frames", "seconds", "iterations", "bridged_frames", "threads"})
    EXPECT_TRUE(s.contains(key)) << key;
  EXPECT_EQ(s["frames"], 120);
  ASSERT_EQ(stats["frames"].size(), 120u);
  for (const auto& f : stats["frames"]) {
    EXPECT_TRUE(f["residual"].is_number());
    EXPECT_TRUE(f["iterations"].is_number_integer());
    EXPECT_TRUE(f["flags"].is_array());
  }
  EXPECT_EQ(stats["markers"].size(), 41u);

  // Recompute the marker RMS from the written BVH: FK of the BVH (same joints by name, same
  // global frames for an ASF skeleton) skinned with the subject's layout against the take.
  const Subject subject = read_subject(subject_path);
  const BvhFile bvh = read_bvh(tmp / "out.bvh");
  ASSERT_EQ(bvh.skeleton.num_joints(), subject.skeleton.num_joints());
  const MarkerTake take = read_marker_take(take_path);
  const MarkerMatch match = match_markers(subject.layout, take);
  std::vector<RigidTransform> g(bvh.skeleton.num_joints()), gs(subject.skeleton.num_joints());
  std::vector<Eigen::Vector3d> x(subject.layout.num_markers());
  double sse = 0.0;
  long n = 0;
  for (int f = 0; f < bvh.motion.num_frames; ++f) {
    forward_kinematics(bvh.skeleton, bvh.motion.frame(f), g.data());
    for (int j = 0; j < subject.skeleton.num_joints(); ++j)
      gs[j] = g[bvh.skeleton.find_joint(subject.skeleton.joint(j).name)];
    skin_markers(subject, gs.data(), x.data());
    for (int m = 0; m < subject.layout.num_markers(); ++m) {
      const int c = match.take_column[m];
      if (!take.valid(f, c)) continue;
      sse += (x[m] - take.position(f, c)).squaredNorm();
      ++n;
    }
  }
  const double rms = std::sqrt(sse / n);
  // The BVH holds 12 significant digits and the TRC 1e-5 m per coordinate: agreement to 1 um.
  EXPECT_NEAR(s["marker_rms"].get<double>(), rms, 1e-6);
  // The subject's own take: our solve fits at least as well as Vicon's (28 mm, docs/calibration.md).
  EXPECT_LT(rms, 0.028);
}

TEST(CliSolve, UnknownTemplateListsTheAvailableOnes) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto r = run_cli("solve " + quoted(data_file("takes/cmu-135_02/135_02.c3d")) + " --template nope -o " +
                         quoted(tmp / "out.bvh"));
  EXPECT_EQ(r.exit_code, 1);
  std::string names;
  for (const auto& n : builtin_template_names()) names += (names.empty() ? "" : ", ") + n;
  EXPECT_NE(r.err.find("unknown template 'nope' (available: " + (names.empty() ? "none" : names) + ")"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(std::filesystem::exists(tmp / "out.bvh"));
}

TEST(CliSolve, MissingMarkersAreListed) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto take_path = short_take(tmp, "takes/cmu-135_02/135_02.c3d", 10, {"LFHD", "RTOE"});
  const std::string subject = " --subject " + quoted(calibrated_subject(tmp));
  auto r = run_cli("solve " + quoted(take_path) + subject + " -o " + quoted(tmp / "out.bvh"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("LFHD"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("RTOE"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(tmp / "out.bvh"));
  // Allowed, they are treated as unseen.
  r = run_cli("solve " + quoted(take_path) + subject + " --allow-missing -o " + quoted(tmp / "out.bvh"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(tmp / "out.bvh"));
}

TEST(CliSolve, ChoosesASubjectWhenNoneIsGivenAndNeverWritesOverTheInput) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  // Too short to calibrate the template that fits it: a clear error, nothing written.
  auto take_path = short_take(tmp, "takes/cmu-135_02/135_02.c3d", 5);
  auto r = run_cli("solve " + quoted(take_path) + " -o " + quoted(tmp / "out.bvh"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("frames"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(tmp / "out.bvh"));
  // Long enough: cmu41 calibrated to the take, said in one note.
  take_path = short_take(tmp, "takes/cmu-135_02/135_02.c3d", 240);
  r = run_cli("solve " + quoted(take_path) + " -o " + quoted(tmp / "out.bvh"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("calibrated from the take with the built-in template cmu41"), std::string::npos) << r.err;
  EXPECT_TRUE(std::filesystem::exists(tmp / "out.bvh"));
  const std::string before = read_file(take_path);
  r = run_cli("solve " + quoted(take_path) + " --subject " + quoted(calibrated_subject(tmp)) + " -o " +
              quoted(take_path));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_EQ(read_file(take_path), before);
}

TEST(CliCalibrate, WritesASubjectThatReproducesTheResiduals) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto dir = data_file("takes/cmu-135_02");
  const auto r = run_cli("calibrate --markers " + quoted(dir / "135_02.c3d") + " --motion " +
                         quoted(dir / "135_02.amc") + " --skeleton " + quoted(dir / "135.asf") + " -o " +
                         quoted(tmp / "s.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("LFHD"), std::string::npos);
  EXPECT_NE(r.out.find("lab: scale"), std::string::npos);
  // The written subject, skinned with the same solve, gives the RMS the table states.
  const Subject subject = read_subject(tmp / "s.json");
  EXPECT_EQ(subject.layout.num_markers(), 41);
  const SkeletonMotion sm = read_skeleton_motion(dir / "135_02.amc", dir / "135.asf");
  const SkinnedResiduals res = skinned_residuals(subject, read_marker_take(dir / "135_02.c3d"), sm.motion);
  char rms[32];
  std::snprintf(rms, sizeof rms, "RMS %.2f mm", 1e3 * res.rms);
  EXPECT_NE(r.out.find(rms), std::string::npos) << rms << "\n" << r.out;
}

TEST(CliCalibrate, FrameCountMismatchNeedsAnOffset) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto dir = data_file("takes/cmu-135_02");
  const auto take_path = short_take(tmp, "takes/cmu-135_02/135_02.c3d", 300);
  auto r = run_cli("calibrate --markers " + quoted(take_path) + " --motion " + quoted(dir / "135_02.amc") +
                   " --skeleton " + quoted(dir / "135.asf") + " -o " + quoted(tmp / "s.json"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("the take has 300 frames and the motion 5202"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(tmp / "s.json"));
  r = run_cli("calibrate --markers " + quoted(take_path) + " --motion " + quoted(dir / "135_02.amc") +
              " --skeleton " + quoted(dir / "135.asf") + " --frame-offset 0 -o " + quoted(tmp / "s.json"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("300 frames"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(tmp / "s.json"));
}

TEST(CliCalibrate, MissingSkeletonAndNeverValidMarkers) {
  KINREPAIR_REQUIRE_DATA();
  TempDir tmp;
  const auto dir = data_file("takes/cmu-135_02");
  auto r = run_cli("calibrate --markers " + quoted(dir / "135_02.c3d") + " --motion " + quoted(dir / "135_02.amc") +
                   " -o " + quoted(tmp / "s.json"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("needs its ASF skeleton"), std::string::npos) << r.err;
  // A take whose marker LFHD is never valid: an error naming it, or skipped on request.
  MarkerTake t = read_marker_take(dir / "135_02.c3d");
  const int lfhd = t.find_marker("LFHD");
  for (int f = 0; f < t.num_frames(); ++f) t.set_valid(f, lfhd, false);
  trc::write(tmp / "t.trc", trc::from_marker_take(t));
  const std::string base = "calibrate --markers " + quoted(tmp / "t.trc") + " --motion " + quoted(dir / "135_02.amc") +
                           " --skeleton " + quoted(dir / "135.asf") + " -o " + quoted(tmp / "s.json");
  r = run_cli(base);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("male:LFHD"), std::string::npos) << r.err;
  r = run_cli(base + " --skip-never-valid");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("warning"), std::string::npos) << r.err;
  EXPECT_EQ(read_subject(tmp / "s.json").layout.num_markers(), 40);
}

}  // namespace
}  // namespace kinrepair
