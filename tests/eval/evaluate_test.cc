// The harness's scoring: exact repairs score 0, known offsets score that offset, the `original` row by hand,
// the method registry; and one real take end to end (Slow).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <map>

#include "kinrepair/calibrate/from_motion.h"
#include "kinrepair/calibrate/inputs.h"
#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/error.h"
#include "kinrepair/eval/evaluate.h"
#include "kinrepair/eval/methods.h"
#include "kinrepair/subject/skinning.h"
#include "eval/report_json.h"
#include "test_support.h"

namespace kinrepair {
namespace {

// Returns the clean take moved by a fixed transform (identity: an exact repair).
class CleanPlus : public RepairMethod {
 public:
  CleanPlus(const MarkerTake& clean, Eigen::Matrix3d rotation, Eigen::Vector3d offset)
      : clean_(clean), rotation_(rotation), offset_(offset) {}
  std::string name() const override { return "clean-plus"; }
  MarkerTake repair(const MarkerTake&, const RepairContext&) const override {
    MarkerTake out = clean_;
    for (int f = 0; f < out.num_frames(); ++f)
      for (int m = 0; m < out.num_markers(); ++m)
        if (out.valid(f, m)) out.position(f, m) = rotation_ * clean_.position(f, m) + offset_;
    return out;
  }

 private:
  const MarkerTake& clean_;
  Eigen::Matrix3d rotation_;
  Eigen::Vector3d offset_;
};

// The cmu41 template moving through a few poses, skinned: a clean take whose solve is exact.
struct SkinnedTake {
  Subject subject = load_template("cmu41");
  MarkerTake clean;
  SkinnedTake(int frames = 48) {
    const Skeleton& s = subject.skeleton;
    Motion motion(frames, s.num_channels(), 1.0 / 120);
    for (int f = 0; f < frames; ++f) {
      for (int c = 0; c < s.num_channels(); ++c) {
        if (s.channel_joint(c) == 0) continue;  // root at the origin, unturned
        const double v = is_rotation(s.channel_dof(c)) ? 0.15 * std::sin(0.05 * f + 0.7 * c) : 0.0;
        const ChannelLimit& lim = s.channel_limit(c);
        motion.at(f, c) = std::clamp(v, lim.lo, lim.hi);
      }
    }
    clean = skin_markers(subject, motion);
  }
};

std::vector<RepairMethodPtr> one(RepairMethodPtr m) {
  std::vector<RepairMethodPtr> v;
  v.push_back(std::move(m));
  return v;
}

EvalOptions two_threads() {
  EvalOptions o;
  o.num_threads = 2;
  return o;
}

TEST(Scoring, ExactRepairScoresZero) {
  const SkinnedTake t;
  const std::vector<Corruption> corruptions = {corrupt_take(t.clean, CorruptionProfile::named("default"), 1)};
  const EvalReport r = evaluate(t.clean, &t.subject, corruptions,
                                one(std::make_unique<CleanPlus>(t.clean, Eigen::Matrix3d::Identity(),
                                                                Eigen::Vector3d::Zero())),
                                two_threads());
  ASSERT_EQ(r.rows.size(), 1u);
  EXPECT_GT(r.rows[0].all.samples, 0);
  EXPECT_EQ(r.rows[0].all.dpos_cm(), 0.0);
  EXPECT_EQ(r.rows[0].all.drot_deg(), 0.0);
  EXPECT_EQ(r.rows[0].all.unrepaired_share(), 0.0);
}

TEST(Scoring, ConstantOffsetScoresThatOffset) {
  const SkinnedTake t;
  const std::vector<Corruption> corruptions = {corrupt_take(t.clean, CorruptionProfile::named("gaps"), 2),
                                               corrupt_take(t.clean, CorruptionProfile::named("swaps"), 3)};
  const EvalReport r = evaluate(
      t.clean, nullptr, corruptions,
      one(std::make_unique<CleanPlus>(t.clean, Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.03, 0.04, 0.0))));
  EXPECT_NEAR(r.rows[0].all.dpos_cm(), 5.0, 1e-9);
  EXPECT_FALSE(r.rotations);
  EXPECT_TRUE(std::isnan(r.rows[0].all.drot_deg()));
  for (const ScoreCell& c : r.rows[0].kinds) {
    if (c.samples > 0) {
      EXPECT_NEAR(c.dpos_cm(), 5.0, 1e-9);
    }
  }
  EXPECT_EQ(r.rows[0].takes, 2);
}

TEST(Scoring, RotationOffsetGivesThatAngle) {
  const SkinnedTake t;
  const std::vector<Corruption> corruptions = {corrupt_take(t.clean, CorruptionProfile::named("default"), 4)};
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(10.0 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const EvalReport r = evaluate(t.clean, &t.subject, corruptions,
                                one(std::make_unique<CleanPlus>(t.clean, turn, Eigen::Vector3d::Zero())),
                                two_threads());
  // Every joint's global rotation turns by the same 10 degrees about the lab vertical, but for the two
  // neck joints: no marker rides them, and the solve started from the clean poses shares the head's
  // turn between them in its own way (about 11.7 and 11.9 degrees; 2 of 31 joints).
  EXPECT_NEAR(r.rows[0].all.drot_deg(), 10.0 + (1.7 + 1.9) / 31, 0.03);
  EXPECT_GT(r.rows[0].all.rotation_pairs, 0);
}

// 10 frames, 3 markers moving along x by 1 cm per frame.
MarkerTake tiny() {
  MarkerTake t(10, 3);
  t.rate = 100;
  t.labels = {"A", "B", "C"};
  for (int f = 0; f < 10; ++f)
    for (int m = 0; m < 3; ++m) t.set(f, m, Eigen::Vector3d(0.01 * f, m, 0));
  return t;
}

// A gap of marker A on frames 3-4, a spike of 10 cm on marker B at frame 5.
Corruption gap_and_spike(const MarkerTake& clean) {
  Corruption c;
  c.take = clean;
  c.take.set_valid(3, 0, false);
  c.take.set_valid(4, 0, false);
  c.take.position(5, 1) += Eigen::Vector3d(0.1, 0, 0);
  c.intervals = {{0, 3, 4, CorruptionKind::kGap, GapBucket::kShort, -1, "parametric"},
                 {1, 5, 5, CorruptionKind::kSpike, GapBucket::kNone, -1, "parametric"}};
  return c;
}

TEST(Scoring, OriginalRowByHand) {
  const MarkerTake clean = tiny();
  const Corruption c = gap_and_spike(clean);
  const EvalReport r = evaluate(clean, nullptr, {c}, one(make_original_method()));
  const MethodScore& s = r.rows[0];
  // Frame 3 held from frame 2 (1 cm off), frame 4 from frame 5 (1 cm), the spike 10 cm: 12 cm / 3 samples.
  EXPECT_EQ(s.all.samples, 3);
  EXPECT_NEAR(s.all.dpos_cm(), 4.0, 1e-12);
  EXPECT_NEAR(s.all.unrepaired_share(), 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(s.buckets[0].dpos_cm(), 1.0, 1e-12);
  EXPECT_EQ(s.buckets[1].samples, 0);
  EXPECT_NEAR(s.kinds[static_cast<int>(CorruptionKind::kSpike)].dpos_cm(), 10.0, 1e-12);
  const nlohmann::json j = report_to_json(r);
  EXPECT_EQ(j["rows"][0]["method"], "original");
  EXPECT_NEAR(j["rows"][0]["dpos_cm"].get<double>(), 4.0, 1e-12);
  EXPECT_TRUE(j["rows"][0]["drot_deg"].is_null());
  EXPECT_EQ(j["rows"][0]["buckets"]["short"]["samples"], 2);
  EXPECT_TRUE(j["rows"][0]["buckets"]["medium"]["dpos_cm"].is_null());
  EXPECT_NEAR(j["rows"][0]["kinds"]["spike"]["dpos_cm"].get<double>(), 10.0, 1e-12);
}

TEST(Scoring, DamageAndDetectionByHand) {
  // The corruption of OriginalRowByHand; a method that fills the gap, leaves the spike, moves one clean
  // sample by 1 cm and another by 1 mm, and removes a third.
  class Edits : public RepairMethod {
   public:
    std::string name() const override { return "edits"; }
    MarkerTake repair(const MarkerTake& broken, const RepairContext&) const override {
      MarkerTake out = broken;
      out.set(3, 0, Eigen::Vector3d(0.03, 0, 0));
      out.set(4, 0, Eigen::Vector3d(0.04, 0, 0));
      out.position(7, 2) += Eigen::Vector3d(0, 0.01, 0);
      out.position(8, 2) += Eigen::Vector3d(0, 0, 0.001);
      out.set_valid(9, 1, false);
      return out;
    }
  };
  const MarkerTake clean = tiny();
  const Corruption c = gap_and_spike(clean);
  const EvalReport r = evaluate(clean, nullptr, {c}, one(std::make_unique<Edits>()));
  const DamageScore& d = r.rows[0].damage;
  EXPECT_EQ(d.clean_samples, 27);  // 30 samples, 3 corrupted
  EXPECT_EQ(d.clean_changed, 3);
  EXPECT_EQ(d.clean_moved, 1);
  EXPECT_NEAR(d.clean_moved_mean_mm(), 10.0, 1e-9);
  EXPECT_NEAR(d.clean_moved_pct(), 100.0 / 27.0, 1e-9);
  EXPECT_EQ(d.corrupted_changed, 2);
  EXPECT_NEAR(d.precision(), 2.0 / 5.0, 1e-12);
  EXPECT_NEAR(r.rows[0].recall(static_cast<int>(CorruptionKind::kGap)), 1.0, 1e-12);
  EXPECT_NEAR(r.rows[0].recall(static_cast<int>(CorruptionKind::kSpike)), 0.0, 1e-12);
  EXPECT_TRUE(std::isnan(r.rows[0].recall(static_cast<int>(CorruptionKind::kSwap))));
  const nlohmann::json j = report_to_json(r)["rows"][0];
  EXPECT_EQ(j["clean_moved"], 1);
  EXPECT_NEAR(j["clean_changed_pct"].get<double>(), 300.0 / 27.0, 1e-9);
  EXPECT_NEAR(j["kinds"]["gap"]["recall"].get<double>(), 1.0, 1e-12);
  EXPECT_TRUE(j["kinds"]["swap"]["recall"].is_null());
  // The unchanged input damages nothing and changes nothing.
  const EvalReport original = evaluate(clean, nullptr, {c}, one(make_original_method()));
  EXPECT_EQ(original.rows[0].damage.clean_changed, 0);
  EXPECT_TRUE(std::isnan(original.rows[0].damage.precision()));
  EXPECT_NE(report_to_markdown(r).find("| edits | "), std::string::npos);
  EXPECT_NE(report_to_markdown(r).find("3.704 %"), std::string::npos);  // 1 of 27 moved
}

TEST(Scoring, MarkerValidNowhereTakesTheFrameCentroid) {
  const MarkerTake clean = tiny();
  Corruption c;
  c.take = clean;
  for (int f = 0; f < 10; ++f) c.take.set_valid(f, 2, false);
  c.intervals = {{2, 1, 8, CorruptionKind::kGap, GapBucket::kShort, -1, "parametric"}};
  long unrepaired = 0;
  const MarkerTake held = complete_for_scoring(c.take, c.intervals, &unrepaired);
  EXPECT_EQ(unrepaired, 8);
  EXPECT_FALSE(held.valid(0, 2));  // not corrupted: left as the method returned it
  EXPECT_TRUE(held.valid(4, 2));
  EXPECT_NEAR((held.position(4, 2) - Eigen::Vector3d(0.04, 0.5, 0)).norm(), 0.0, 1e-12);
}

TEST(Scoring, WrongSizeIsAnError) {
  class Shrink : public RepairMethod {
   public:
    std::string name() const override { return "shrink"; }
    MarkerTake repair(const MarkerTake&, const RepairContext&) const override { return MarkerTake(2, 1); }
  };
  const MarkerTake clean = tiny();
  Corruption c;
  c.take = clean;
  EXPECT_THROW(evaluate(clean, nullptr, {c}, one(std::make_unique<Shrink>())), Error);
}

TEST(Methods, Registry) {
  const std::vector<std::string> names = method_names();
  ASSERT_GE(names.size(), 9u);
  EXPECT_EQ(names[0], "original");
  EXPECT_EQ(names[1], "ordinary-solve");
  for (const char* fill : {"linear", "spline", "quintic", "pattern", "rigid", "pca", "polynomial", "local"})
    EXPECT_NE(std::find(names.begin(), names.end(), fill), names.end()) << fill;
  const std::vector<RepairMethodPtr> some = make_methods("linear,original,linear");
  ASSERT_EQ(some.size(), 2u);
  EXPECT_EQ(some[0]->name(), "linear");
  EXPECT_EQ(some[1]->name(), "original");
  EXPECT_EQ(make_methods("all").size(), names.size());
  try {
    make_methods("linear,nope");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("nope"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("ordinary-solve"), std::string::npos);
  }
  EXPECT_THROW(make_methods(""), Error);
}

TEST(Methods, OrdinarySolveRebuildsEveryLayoutMarker) {
  const SkinnedTake t;
  const Corruption c = corrupt_take(t.clean, CorruptionProfile::named("gaps"), 5);
  RepairContext context;
  context.subject = &t.subject;
  context.num_threads = 2;
  const MarkerTake out = make_ordinary_solve_method()->repair(c.take, context);
  for (std::uint8_t v : out.valid_mask()) EXPECT_TRUE(v);
  // Gaps only: the solve of the remaining markers is still close to the truth on average (limbs whose
  // markers are all gone are not determined).
  double sum = 0.0;
  for (int f = 0; f < out.num_frames(); ++f)
    for (int m = 0; m < out.num_markers(); ++m) sum += (out.position(f, m) - t.clean.position(f, m)).norm();
  EXPECT_LT(sum / (out.num_frames() * out.num_markers()), 0.01);
  EXPECT_THROW(make_ordinary_solve_method()->repair(c.take, RepairContext{}), Error);
}

// End to end on a real take: every method on two corrupted copies of HDM05 dg (202 frames).
TEST(EvaluateSlow, RealTakeEveryMethod) {
  KINREPAIR_REQUIRE_DATA();
  const auto dir = testing::data_file("takes/hdm05-dg");
  const MarkerTake clean = read_marker_take(dir / "HDM_dg_06-03_03_120.c3d");
  const SkeletonMotion sm = read_skeleton_motion(dir / "HDM_dg_06-03_03_120.amc", dir / "HDM_dg.asf");
  const Calibration cal = calibrate_from_motion(clean, sm.skeleton, sm.motion);
  const GapPatternLibrary library = GapPatternLibrary::load_default(testing::data_dir());
  const std::vector<Corruption> corruptions = {
      corrupt_take(clean, CorruptionProfile::named("default"), 1, &library),
      corrupt_take(clean, CorruptionProfile::named("default"), 2, &library)};
  const EvalReport r = evaluate(clean, &cal.subject, corruptions, make_methods("all"), two_threads());
  ASSERT_EQ(r.rows.size(), method_names().size());
  std::map<std::string, const MethodScore*> by_name;
  for (const MethodScore& s : r.rows) {
    by_name[s.method] = &s;
    EXPECT_TRUE(std::isfinite(s.all.dpos_cm())) << s.method;
    EXPECT_TRUE(std::isfinite(s.all.drot_deg())) << s.method;
    EXPECT_EQ(s.takes, 2);
  }
  // A linear fill beats leaving the gaps; the ordinary solve leaves nothing invalid.
  EXPECT_LT(by_name["linear"]->kinds[0].dpos_cm(), by_name["original"]->kinds[0].dpos_cm());
  EXPECT_EQ(by_name["ordinary-solve"]->all.unrepaired, 0);
  EXPECT_GT(by_name["original"]->all.unrepaired, 0);
  // Scores do not depend on the thread count.
  EvalOptions one_thread;
  one_thread.num_threads = 1;
  const EvalReport again = evaluate(clean, &cal.subject, corruptions, make_methods("original,ordinary-solve"), one_thread);
  EXPECT_EQ(again.rows[0].all.drot_sum_rad, by_name["original"]->all.drot_sum_rad);
  EXPECT_EQ(again.rows[1].all.dpos_sum_m, by_name["ordinary-solve"]->all.dpos_sum_m);
}

}  // namespace
}  // namespace kinrepair
