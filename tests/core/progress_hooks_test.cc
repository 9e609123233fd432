// The progress hooks of the long library calls (solve_take, repair_take, evaluate): called, monotone,
// reaching their total, and without any effect on the results.
#include <mutex>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/progress.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/eval/evaluate.h"
#include "kinrepair/eval/methods.h"
#include "kinrepair/repair/repair.h"
#include "kinrepair/solve/solver.h"
#include "kinrepair/subject/skinning.h"
#include "kinrepair/synth/template_motion.h"

namespace kinrepair {
namespace {

// Every call of a hook, checking that calls never overlap.
struct Recorder {
  std::vector<std::pair<std::int64_t, std::int64_t>> calls;
  std::mutex mutex;
  bool overlapped = false;
  ProgressCallback hook() {
    return [this](std::int64_t done, std::int64_t total) {
      std::unique_lock lock(mutex, std::try_to_lock);
      if (!lock.owns_lock()) {
        overlapped = true;
        return;
      }
      calls.emplace_back(done, total);
    };
  }
  // done never decreases, the total never changes, the last call reaches it.
  void expect_monotone_to(std::int64_t total) const {
    EXPECT_FALSE(overlapped);
    ASSERT_FALSE(calls.empty());
    for (std::size_t i = 0; i < calls.size(); ++i) {
      EXPECT_EQ(calls[i].second, total) << "call " << i;
      EXPECT_GT(calls[i].first, 0) << "call " << i;
      if (i > 0) EXPECT_GE(calls[i].first, calls[i - 1].first) << "call " << i;
    }
    EXPECT_EQ(calls.back().first, total);
  }
};

struct Walk {
  Subject subject = load_template("cmu41");
  MarkerTake take;
  explicit Walk(int frames) {
    synth::TemplateMotionOptions o;
    o.frames = frames;
    take = skin_markers(subject, synth::make_template_motion(subject, o));
    take.rate = o.rate;
  }
};

TEST(ProgressHooks, SolveTakeCountsEveryFrameOncePerChunk) {
  const Walk w(600);
  SolveOptions o;
  o.num_threads = 2;
  o.chunk_frames = 256;  // chunks of 256, 256 and 88 frames
  const SolveResult plain = solve_take(w.subject, w.take, o);
  Recorder rec;
  o.progress = rec.hook();
  const SolveResult hooked = solve_take(w.subject, w.take, o);
  rec.expect_monotone_to(600);
  EXPECT_EQ(rec.calls.size(), 3u);
  // The hook changes nothing.
  EXPECT_EQ(hooked.motion.values, plain.motion.values);
  EXPECT_EQ(hooked.rms, plain.rms);
  EXPECT_EQ(hooked.flags, plain.flags);
  // From a given motion too.
  Recorder again;
  o.progress = again.hook();
  solve_take(w.subject, w.take, o, &plain.motion);
  again.expect_monotone_to(600);
}

TEST(ProgressHooks, RepairTakeCountsTheFramesOfEverySolve) {
  const Walk w(300);
  const Corruption broken = corrupt_take(w.take, CorruptionProfile::named("default"), 3);
  RepairOptions o;
  o.run.num_threads = 2;
  const RepairResult plain = repair_take(w.subject, broken.take, o);
  Recorder rec;
  o.run.progress = rec.hook();
  const RepairResult hooked = repair_take(w.subject, broken.take, o);
  rec.expect_monotone_to(4 * 300);  // ordinary, reference, refill and final solve
  EXPECT_GE(rec.calls.size(), 3u);
  EXPECT_EQ(hooked.repaired.positions(), plain.repaired.positions());
  EXPECT_EQ(hooked.repaired.valid_mask(), plain.repaired.valid_mask());
  ASSERT_TRUE(hooked.final && plain.final);
  EXPECT_EQ(hooked.final->motion.values, plain.final->motion.values);

  // A refinement pass adds a solve; no final solve takes one away.
  Recorder refined;
  o.run.progress = refined.hook();
  o.refine_passes = 1;
  o.final_solve = false;
  repair_take(w.subject, broken.take, o);
  refined.expect_monotone_to(4 * 300);
}

// A reference that reports nothing: its part of the count still completes.
class SilentReference : public KinematicReference {
 public:
  std::string name() const override { return "silent"; }
  ReferenceSolve solve(const Subject& subject, const MarkerTake& take, const MarkerMatch& match,
                       const Motion* ordinary, const RunContext& run) const override {
    return RobustSolveReference().solve(subject, take, match, ordinary, {run.num_threads, {}});
  }
};

TEST(ProgressHooks, RepairTakeWithAnotherReferenceStillReachesItsTotal) {
  const Walk w(200);
  RepairOptions o;
  o.run.num_threads = 2;
  Recorder rec;
  o.run.progress = rec.hook();
  const SilentReference reference;
  repair_take(w.subject, w.take, o, &reference);
  rec.expect_monotone_to(4 * 200);
}

TEST(ProgressHooks, EvaluateCountsSeedsTimesMethods) {
  const Walk w(120);
  std::vector<Corruption> corruptions;
  for (std::uint64_t seed : {1, 2, 3}) corruptions.push_back(corrupt_take(w.take, CorruptionProfile::named("gaps"), seed));
  const std::vector<RepairMethodPtr> methods = make_methods("original,linear");
  EvalOptions o;
  o.num_threads = 2;
  Recorder rec;
  o.progress = rec.hook();
  const EvalReport hooked = evaluate(w.take, &w.subject, corruptions, methods, o);
  rec.expect_monotone_to(6);
  const std::vector<std::pair<std::int64_t, std::int64_t>> want = {{1, 6}, {2, 6}, {3, 6}, {4, 6}, {5, 6}, {6, 6}};
  EXPECT_EQ(rec.calls, want);
  o.progress = nullptr;
  const EvalReport plain = evaluate(w.take, &w.subject, corruptions, methods, o);
  EXPECT_EQ(report_to_markdown(hooked, false), report_to_markdown(plain, false));
}

}  // namespace
}  // namespace kinrepair
