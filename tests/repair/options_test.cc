// The repair's options check themselves: each validate() names the setting out of range, its range and
// the value; repair_take refuses bad options before any solve; the nested solves leave threads and
// progress to the run.
#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "kinrepair/core/error.h"
#include "kinrepair/core/frame_grid.h"
#include "kinrepair/repair/reference.h"
#include "kinrepair/repair/repair.h"
#include "kinrepair/repair/report.h"
#include "kinrepair/subject/skinning.h"
#include "kinrepair/synth/template_motion.h"
#include "kinrepair/calibrate/template.h"

namespace kinrepair {
namespace {

// The cmu41 template walking (synth::make_template_motion), markers by skinning: the subject is exact.
struct Walk {
  Subject subject = load_template("cmu41");
  Motion motion;
  MarkerTake clean, take;
  explicit Walk(int frames) {
    synth::TemplateMotionOptions o;
    o.frames = frames;
    motion = synth::make_template_motion(subject, o);
    clean = skin_markers(subject, motion);
    clean.rate = o.rate;
    take = clean;
  }
};

// The message of the Error `o.validate()` throws ("" when it throws none).
template <typename Options>
std::string complaint(const Options& o) {
  try {
    o.validate();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(RepairOptionsValidate, TheDefaultsPass) {
  EXPECT_EQ(complaint(RepairOptions{}), "");
  EXPECT_EQ(complaint(DetectOptions{}), "");
  EXPECT_EQ(complaint(IntervalFillOptions{}), "");
  EXPECT_EQ(complaint(RobustSolveOptions{}), "");
  EXPECT_EQ(complaint(OutlierOptions{}), "");
}

TEST(RepairOptionsValidate, EachLevelNamesTheSettingItsRangeAndTheValue) {
  RepairOptions o;
  o.fill.padding_frames = -1;
  EXPECT_EQ(complaint(o), "repair options: fill.padding_frames must be >= 0, got -1");
  EXPECT_EQ(complaint(o.fill), "fill options: padding_frames must be >= 0, got -1");

  o = {};
  o.detect.path_swap.max_cross_ratio = 2;
  EXPECT_EQ(complaint(o), "repair options: detect.path_swap.max_cross_ratio must be in [0, 1], got 2");

  o = {};
  o.fill.donor_check_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(complaint(o), "repair options: fill.donor_check_m must be finite and >= 0, got nan");

  o = {};
  o.robust.smoothing_window = 4;
  EXPECT_EQ(complaint(o), "repair options: robust.smoothing_window must be odd (or 0 or 1: none), got 4");

  o = {};
  o.robust.outliers.margin_m = -0.01;
  EXPECT_EQ(complaint(o), "repair options: robust.outliers.margin_m must be finite and >= 0, got -0.01");

  o = {};
  o.refill_passes = -2;
  EXPECT_EQ(complaint(o), "repair options: refill_passes must be >= 0, got -2");

  o = {};
  o.ordinary_solve.max_iterations = 0;
  EXPECT_EQ(complaint(o), "repair options: ordinary_solve: solve options: max_iterations must be >= 1, got 0");
}

TEST(RepairOptionsValidate, ThreadsAndProgressBelongToTheRunNotToANestedSolve) {
  RepairOptions o;
  o.robust.solve.num_threads = 2;
  EXPECT_NE(complaint(o).find("robust.solve.num_threads must be left 0"), std::string::npos) << complaint(o);
  o = {};
  o.ordinary_solve.progress = [](std::int64_t, std::int64_t) {};
  EXPECT_NE(complaint(o).find("ordinary_solve.progress must be left empty"), std::string::npos) << complaint(o);
  o = {};
  o.ordinary_solve.allow_missing_markers = false;
  EXPECT_NE(complaint(o).find("ordinary_solve.allow_missing_markers must stay true"), std::string::npos);
  o = {};
  o.run.num_threads = -1;
  EXPECT_EQ(complaint(o), "repair options: run.num_threads must be >= 0, got -1");
}

TEST(RepairOptionsValidate, RepairTakeRefusesBadOptionsBeforeSolving) {
  const Walk s(60);
  RepairOptions o;
  o.fill.limb_check_search = -1;
  bool solved = false;
  o.run.progress = [&](std::int64_t, std::int64_t) { solved = true; };
  EXPECT_THROW(repair_take(s.subject, s.take, o), Error);
  EXPECT_FALSE(solved);
}

// A reference that gives no channels and cannot solve again: the repair runs without its refinement,
// swapped-span re-solve and refill passes, and says so (refill_passes 0).
class PosesOnlyReference : public KinematicReference {
 public:
  explicit PosesOnlyReference(const Motion& truth) : truth_(truth) {}
  std::string name() const override { return "poses-only"; }
  ReferenceSolve solve(const Subject& subject, const MarkerTake&, const MarkerMatch&, const Motion*,
                       const RunContext&) const override {
    ReferenceSolve out;
    out.globals = joint_trajectory(subject.skeleton, truth_);
    return out;
  }

 private:
  Motion truth_;
};

TEST(RepairReference, OneWithoutResolveIsNeitherRefinedNorRefilled) {
  Walk s(240);
  for (int f = 60; f < 140; ++f) s.take.set_valid(f, s.take.find_marker("LELB"), false);
  const PosesOnlyReference reference(s.motion);
  EXPECT_FALSE(reference.can_resolve());
  EXPECT_THROW(reference.resolve(s.subject, s.take, s.motion, 0.0, {}), Error);
  RepairOptions o;
  o.run.num_threads = 2;
  o.refine_passes = 1;
  const RepairResult r = repair_take(s.subject, s.take, o, &reference);
  EXPECT_EQ(r.refill_passes, 0);
  EXPECT_EQ(r.reference_name, "poses-only");
  EXPECT_TRUE(r.reference_settings.empty());
  ASSERT_FALSE(r.intervals.empty());
  // The gap is filled from the true poses: close to the truth.
  const int c = s.take.find_marker("LELB");
  double worst = 0;
  for (int f = 60; f < 140; ++f) worst = std::max(worst, (r.repaired.position(f, c) - s.clean.position(f, c)).norm());
  EXPECT_LT(worst, 0.01);
  // The robust solve can, and reports its settings; the report lists a reference's settings only when
  // it has some.
  const RobustSolveReference robust;
  EXPECT_TRUE(robust.can_resolve());
  // Its traits are its own options', not the repair's (a bar of 0 still means the root is guessed
  // only with none of its markers in view).
  RobustSolveOptions ro;
  ro.smoothing_window = 9;
  ro.prior_trunk_min_markers = 0;
  EXPECT_EQ(RobustSolveReference(ro).traits().smoothing_window, 9);
  EXPECT_EQ(RobustSolveReference(ro).traits().guessed_root_below, 1);
  EXPECT_EQ(reference.traits().guessed_root_below, 2);
  EXPECT_FALSE(robust.settings().empty());
  const nlohmann::json without = nlohmann::json::parse(repair_report_json(r, s.take, o, {"in.c3d", "out.c3d", "", {}}));
  EXPECT_FALSE(without["settings"].contains("robust"));
  EXPECT_EQ(without["settings"]["reference"], "poses-only");
  EXPECT_FALSE(without.contains("subject"));
  RepairOptions plain;
  plain.run.num_threads = 2;
  const RepairResult d = repair_take(s.subject, s.take, plain);
  EXPECT_EQ(d.refill_passes, 1);
  const nlohmann::json with = nlohmann::json::parse(repair_report_json(d, s.take, plain, {"in.c3d", "out.c3d", "cmu41", {}}));
  EXPECT_EQ(with["settings"]["robust"]["smoothing_window"], 7);
  EXPECT_EQ(with["settings"]["reference"], "robust-solve");
  EXPECT_EQ(with["subject"], "cmu41");
}

TEST(FrameGrid, ShapeIndexingRowsAndRelease) {
  FrameGrid<int> g(3, 4, 7);
  EXPECT_EQ(g.num_frames(), 3);
  EXPECT_EQ(g.num_columns(), 4);
  g(2, 1) = 5;
  EXPECT_EQ(g.values()[2 * 4 + 1], 5);  // frame-major
  EXPECT_EQ(g.row(2)[1], 5);
  EXPECT_EQ(g(0, 0), 7);
  g.fill(1);
  EXPECT_EQ(g(2, 1), 1);
  EXPECT_THROW(FrameGrid<int>(2, 2, std::vector<int>(3)), std::invalid_argument);
  g.release();
  EXPECT_TRUE(g.empty());
  EXPECT_EQ(g.num_frames(), 0);
}

}  // namespace
}  // namespace kinrepair

namespace kinrepair {
namespace {

// RepairSummary counted by hand from a made-up result: two intervals of marker 0 (missing, 3 frames of
// which 2 were missing in the input; far, 2 frames), one relabelled interval of marker 1, one gap left.
TEST(RepairSummaryByHand, CountsReasonsSamplesAndWhatIsLeft) {
  MarkerTake input(10, 2);
  input.labels = {"A", "B"};
  for (int f = 0; f < 10; ++f)
    for (int c = 0; c < 2; ++c) input.set(f, c, Eigen::Vector3d(f, c, 0));
  input.set_valid(3, 0, false);
  input.set_valid(4, 0, false);
  input.set_valid(8, 1, false);
  input.set_valid(9, 1, false);
  RepairResult r;
  r.repaired = input;
  r.repaired.set(3, 0, Eigen::Vector3d(3, 0, 0));
  r.repaired.set(4, 0, Eigen::Vector3d(4, 0, 0));  // filled; B's 8-9 left missing
  r.intervals = {{0, 2, 4, IntervalReason::kMissing, 2, "kinematic-cubic"},
                 {0, 6, 7, IntervalReason::kFarFromReference, 0, "kinematic-cubic"},
                 {1, 1, 1, IntervalReason::kRelabelled, 0, "relabelled"}};
  r.left_gaps = {{1, 8, 9, IntervalReason::kMissing, 2, ""}};
  r.changed.assign(20, 0);
  for (const auto& iv : r.intervals)
    for (int f = iv.first; f <= iv.last; ++f) r.changed[static_cast<std::size_t>(f) * 2 + iv.marker] = 1;
  r.input_solve.marker_rms = 0.012;
  r.seconds.total = 0.5;
  const RepairSummary s = summarize_repair(r, input);
  EXPECT_EQ(s.frames, 10);
  EXPECT_EQ(s.intervals, 3u);
  EXPECT_EQ(s.by_reason(IntervalReason::kMissing), 1u);
  EXPECT_EQ(s.by_reason(IntervalReason::kFarFromReference), 1u);
  EXPECT_EQ(s.by_reason(IntervalReason::kJointDisagreement), 0u);
  EXPECT_EQ(s.by_reason(IntervalReason::kRelabelled), 1u);
  EXPECT_EQ(s.filled_samples, 3u + 2u + 1u);
  EXPECT_EQ(s.filled_missing_samples, 2u);
  EXPECT_EQ(s.missing_samples_left, 2u);
  EXPECT_EQ(s.left_gap_samples, 2u);
  EXPECT_DOUBLE_EQ(s.input_solve_rms_m, 0.012);
  EXPECT_FALSE(s.output_solve_rms_m.has_value());
  EXPECT_DOUBLE_EQ(s.frames_per_second, 20.0);
}

}  // namespace
}  // namespace kinrepair
