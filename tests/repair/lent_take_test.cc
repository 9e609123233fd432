// repair_take_lent: the fill works in the caller's take instead of a copy of it. The result is
// repair_take's, bit for bit, and the take comes back as it was, also when the repair throws midway.
#include <cstring>

#include <gtest/gtest.h>

#include "kinrepair/calibrate/template.h"
#include "kinrepair/core/error.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/repair/reference.h"
#include "kinrepair/repair/repair.h"
#include "kinrepair/subject/skinning.h"
#include "kinrepair/synth/template_motion.h"

namespace kinrepair {
namespace {

// The cmu41 template walking, broken the way real sessions break (gaps, swaps, spikes).
struct BrokenWalk {
  Subject subject = load_template("cmu41");
  MarkerTake broken;
  explicit BrokenWalk(int frames, std::uint64_t seed) {
    synth::TemplateMotionOptions o;
    o.frames = frames;
    MarkerTake clean = skin_markers(subject, synth::make_template_motion(subject, o));
    clean.rate = o.rate;
    broken = corrupt_take(clean, CorruptionProfile::named("default"), seed).take;
  }
};

bool same_bits(const MarkerTake& a, const MarkerTake& b) {
  return a.num_frames() == b.num_frames() && a.num_markers() == b.num_markers() && a.labels == b.labels &&
         a.valid_mask() == b.valid_mask() &&
         std::memcmp(a.positions().data(), b.positions().data(), a.positions().size() * sizeof(Eigen::Vector3d)) == 0;
}

TEST(RepairTakeLent, SameResultAndTheTakeComesBackAsItWas) {
  for (const bool relabel : {true, false}) {
    const BrokenWalk w(600, 3);
    RepairOptions o;
    o.run.num_threads = 2;
    o.detect.relabel_swaps = relabel;
    const RepairResult copied = repair_take(w.subject, w.broken, o);
    MarkerTake lent = w.broken;
    const RepairResult in_lent = repair_take_lent(w.subject, lent, o);
    EXPECT_TRUE(same_bits(lent, w.broken)) << "relabel " << relabel;
    EXPECT_TRUE(same_bits(in_lent.repaired, copied.repaired)) << "relabel " << relabel;
    EXPECT_EQ(in_lent.changed, copied.changed);
    ASSERT_EQ(in_lent.intervals.size(), copied.intervals.size());
    int relabelled = 0;
    for (std::size_t i = 0; i < copied.intervals.size(); ++i) {
      EXPECT_EQ(in_lent.intervals[i].first, copied.intervals[i].first);
      EXPECT_EQ(in_lent.intervals[i].last, copied.intervals[i].last);
      EXPECT_EQ(in_lent.intervals[i].fill, copied.intervals[i].fill);
      relabelled += copied.intervals[i].fill == "relabelled";
    }
    // The take differs from the repair's working copy: samples given back to their labels (with
    // relabelling) and marked samples made invalid, all undone.
    if (relabel) EXPECT_GT(relabelled, 0);
    EXPECT_GT(copied.intervals.size(), 20u);
  }
}

// A reference whose re-solve of the whole take fails: the repair throws from inside the fill stage's
// refill pass, while the take is the fill's working copy (a re-solve of a swapped span, shorter, runs).
class FailingRefill : public RobustSolveReference {
 public:
  explicit FailingRefill(int frames) : frames_(frames) {}
  ReferenceSolve resolve(const Subject& subject, const MarkerTake& markers, Motion start, double tolerance,
                         const RunContext& run) const override {
    if (markers.num_frames() == frames_) throw Error("refill failed on purpose");
    return RobustSolveReference::resolve(subject, markers, std::move(start), tolerance, run);
  }

 private:
  int frames_;
};

TEST(RepairTakeLent, TheTakeComesBackWhenTheRepairThrows) {
  const BrokenWalk w(400, 5);
  RepairOptions o;
  o.run.num_threads = 1;
  ASSERT_GT(o.refill_passes, 0);
  MarkerTake lent = w.broken;
  const FailingRefill failing(w.broken.num_frames());
  try {
    repair_take_lent(w.subject, lent, o, &failing);
    ADD_FAILURE() << "no throw";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "refill failed on purpose");
  }
  EXPECT_TRUE(same_bits(lent, w.broken));
}

}  // namespace
}  // namespace kinrepair
