// Corruption: determinism, truth = exactly the changed samples, buckets, clean-valid only, rates.
#include <gtest/gtest.h>

#include <cmath>

#include "kinrepair/core/error.h"
#include "kinrepair/corrupt/corrupt.h"
#include "kinrepair/io/c3d.h"
#include "kinrepair/synth/walker.h"
#include "corrupt/truth_json.h"
#include "test_support.h"

namespace kinrepair {
namespace {

MarkerTake walker(int frames = 1200, double gaps = 0.0) {
  synth::WalkerOptions o;
  o.frames = frames;
  o.gap_fraction = gaps;
  return synth::make_walker_take(o);
}

bool same(const MarkerTake& a, const MarkerTake& b) {
  return a.valid_mask() == b.valid_mask() && a.positions() == b.positions();
}

long eligible_samples(const MarkerTake& t) {
  long n = 0;
  for (std::uint8_t v : t.valid_mask()) n += v;
  return n;
}

CorruptionProfile everything() {
  CorruptionProfile p;
  p.gap_fraction = 0.05;
  p.swap_fraction = 0.02;
  p.spike_fraction = 0.005;
  p.shift_fraction = 0.01;
  p.noise_fraction = 0.02;
  return p;
}

TEST(Corruption, DeterministicPerSeedAndSeedsDiffer) {
  const MarkerTake clean = walker();
  const CorruptionProfile p = CorruptionProfile::named("default");
  const Corruption a = corrupt_take(clean, p, 7), b = corrupt_take(clean, p, 7), c = corrupt_take(clean, p, 8);
  EXPECT_TRUE(same(a.take, b.take));
  ASSERT_EQ(a.intervals.size(), b.intervals.size());
  for (std::size_t i = 0; i < a.intervals.size(); ++i) {
    EXPECT_EQ(a.intervals[i].marker, b.intervals[i].marker);
    EXPECT_EQ(a.intervals[i].first, b.intervals[i].first);
    EXPECT_EQ(a.intervals[i].last, b.intervals[i].last);
    EXPECT_EQ(a.intervals[i].kind, b.intervals[i].kind);
  }
  EXPECT_FALSE(same(a.take, c.take));
  EXPECT_EQ(a.seed, 7u);
  EXPECT_EQ(a.profile, "default");
}

TEST(Corruption, TruthCoversExactlyTheChangedSamples) {
  const MarkerTake clean = walker(1200, 0.03);  // with gaps of its own
  for (std::uint64_t seed : {1, 2, 3}) {
    const Corruption c = corrupt_take(clean, everything(), seed);
    const std::vector<int> map = interval_index_map(c.intervals, clean.num_frames(), clean.num_markers());
    long corrupted = 0;
    for (int f = 0; f < clean.num_frames(); ++f) {
      for (int m = 0; m < clean.num_markers(); ++m) {
        const bool changed = clean.valid(f, m) != c.take.valid(f, m) ||
                             (clean.valid(f, m) && clean.position(f, m) != c.take.position(f, m));
        const int i = map[static_cast<std::size_t>(f) * clean.num_markers() + m];
        EXPECT_EQ(changed, i > 0) << "frame " << f << " marker " << m;
        if (i > 0) {
          ++corrupted;
          // Only clean-valid samples are corrupted; a gap is invalid afterwards, anything else valid.
          EXPECT_TRUE(clean.valid(f, m));
          EXPECT_EQ(c.take.valid(f, m), c.intervals[i - 1].kind != CorruptionKind::kGap);
        }
      }
    }
    long total = 0;
    for (const CorruptedInterval& iv : c.intervals) total += iv.length();
    EXPECT_EQ(total, corrupted) << "intervals overlap";
    // Clean gaps stay gaps.
    for (std::size_t s = 0; s < clean.valid_mask().size(); ++s) {
      if (!clean.valid_mask()[s]) {
        EXPECT_FALSE(c.take.valid_mask()[s]);
      }
    }
  }
}

TEST(Corruption, BucketsFollowTheGapLength) {
  EXPECT_EQ(gap_bucket(1, 120), GapBucket::kShort);
  EXPECT_EQ(gap_bucket(29, 120), GapBucket::kShort);
  EXPECT_EQ(gap_bucket(30, 120), GapBucket::kMedium);
  EXPECT_EQ(gap_bucket(119, 120), GapBucket::kMedium);
  EXPECT_EQ(gap_bucket(120, 120), GapBucket::kLong);
  EXPECT_EQ(gap_bucket(59, 240), GapBucket::kShort);
  const MarkerTake clean = walker(2400);
  CorruptionProfile p;
  p.gap_fraction = 0.1;
  const Corruption c = corrupt_take(clean, p, 3);
  int seen[4] = {};
  for (const CorruptedInterval& iv : c.intervals) {
    ASSERT_EQ(iv.kind, CorruptionKind::kGap);
    EXPECT_EQ(iv.bucket, gap_bucket(iv.length(), clean.rate));
    EXPECT_EQ(iv.source, "parametric");
    EXPECT_LE(iv.length(), 4 * 120);
    EXPECT_GE(iv.first, 1);  // parametric gaps never touch the ends
    EXPECT_LE(iv.last, clean.num_frames() - 2);
    ++seen[static_cast<int>(iv.bucket)];
  }
  EXPECT_GT(seen[1], 0);
  EXPECT_GT(seen[2], 0);
  EXPECT_GT(seen[3], 0);
}

TEST(Corruption, ProfileRatesRoughlyHonoured) {
  const MarkerTake clean = walker(2400, 0.02);
  const CorruptionProfile p = everything();
  const Corruption c = corrupt_take(clean, p, 11);
  long samples[kNumCorruptionKinds] = {};
  for (const CorruptedInterval& iv : c.intervals) samples[static_cast<int>(iv.kind)] += iv.length();
  const double eligible = static_cast<double>(eligible_samples(clean));
  const double want[kNumCorruptionKinds] = {p.gap_fraction, p.swap_fraction, p.spike_fraction, p.shift_fraction,
                                            p.noise_fraction};
  for (int k = 0; k < kNumCorruptionKinds; ++k) {
    const double got = samples[k] / eligible;
    EXPECT_GE(got, want[k]) << corruption_kind_name(static_cast<CorruptionKind>(k));
    EXPECT_LE(got, 1.5 * want[k]) << corruption_kind_name(static_cast<CorruptionKind>(k));
  }
}

TEST(Corruption, GroupsAndSwapsAreBetweenRelatedMarkers) {
  const MarkerTake clean = walker(2400);
  CorruptionProfile p;
  p.gap_fraction = 0.05;
  p.group_probability = 1.0;
  p.swap_fraction = 0.02;
  const Corruption c = corrupt_take(clean, p, 5);
  int swaps = 0;
  for (const CorruptedInterval& iv : c.intervals) {
    if (iv.kind != CorruptionKind::kSwap) continue;
    ++swaps;
    ASSERT_GE(iv.partner, 0);
    // The partner carries this marker's samples over the same frames, and they were close.
    bool mirrored = false;
    for (const CorruptedInterval& other : c.intervals)
      mirrored |= other.marker == iv.partner && other.partner == iv.marker && other.first == iv.first &&
                  other.last == iv.last;
    EXPECT_TRUE(mirrored);
    for (int f = iv.first; f <= iv.last; ++f) EXPECT_EQ(c.take.position(f, iv.marker), clean.position(f, iv.partner));
    double sum = 0.0;
    for (int f = iv.first; f <= iv.last; ++f) sum += (clean.position(f, iv.marker) - clean.position(f, iv.partner)).norm();
    EXPECT_LT(sum / iv.length(), p.swap_max_distance_m);
  }
  EXPECT_GT(swaps, 0);
}

TEST(Corruption, HoldenProfileMatchesItsRates) {
  const MarkerTake clean = walker(2400);
  const Corruption c = corrupt_take(clean, CorruptionProfile::named("holden"), 1);
  long gaps = 0, spikes = 0;
  for (const CorruptedInterval& iv : c.intervals) {
    (iv.kind == CorruptionKind::kGap ? gaps : spikes) += iv.length();
    EXPECT_EQ(iv.source, "holden");
  }
  // E|N(0, 0.1)| clipped at 0.2 is about 0.078; spikes come only from the samples not occluded.
  const double eligible = static_cast<double>(eligible_samples(clean));
  EXPECT_NEAR(gaps / eligible, 0.078, 0.012);
  EXPECT_NEAR(spikes / eligible, 0.078 * (1 - 0.078), 0.012);
}

TEST(Corruption, UnlabelledPointsAndInvalidInput) {
  MarkerTake clean = walker(600);
  clean.labels[0] = "*0";
  CorruptionProfile p = everything();
  p.gap_fraction = 0.2;
  const Corruption c = corrupt_take(clean, p, 2);
  for (const CorruptedInterval& iv : c.intervals) EXPECT_NE(iv.marker, 0);
  p.gap_fraction = 1.5;
  EXPECT_THROW(corrupt_take(clean, p, 1), Error);
  EXPECT_THROW(CorruptionProfile::named("nope"), Error);
  MarkerTake no_rate = walker(100);
  no_rate.rate = 0;
  EXPECT_THROW(corrupt_take(no_rate, everything(), 1), Error);
}

TEST(BodyRegion, FromLabels) {
  EXPECT_EQ(body_region("male:LFHD"), BodyRegion::kHead);
  EXPECT_EQ(body_region("RKNE"), BodyRegion::kRightLeg);
  EXPECT_EQ(body_region("LSHN"), BodyRegion::kLeftLeg);
  EXPECT_EQ(body_region("LSHO"), BodyRegion::kLeftArm);
  EXPECT_EQ(body_region("RFIN"), BodyRegion::kRightArm);
  EXPECT_EQ(body_region("RBAC"), BodyRegion::kTorso);
  EXPECT_EQ(body_region("STRN"), BodyRegion::kTorso);
  EXPECT_EQ(body_region("LFWT"), BodyRegion::kPelvis);
  EXPECT_EQ(body_region("R_THIGH_1"), BodyRegion::kRightLeg);
  EXPECT_EQ(body_region("L_SHANK_3"), BodyRegion::kLeftLeg);
  EXPECT_EQ(body_region("SACRUM"), BodyRegion::kPelvis);
  EXPECT_EQ(body_region("R_ASIS"), BodyRegion::kPelvis);
  EXPECT_EQ(body_region("*0"), BodyRegion::kUnknown);
  EXPECT_EQ(body_side("RBAC"), 1);
  EXPECT_EQ(body_side("L_MT_5"), -1);
  EXPECT_EQ(body_side("C7"), 0);
}

TEST(Truth, JsonRoundTripAndErrors) {
  const MarkerTake clean = walker(600);
  const Corruption c = corrupt_take(clean, everything(), 4);
  const Truth t = truth_of(c);
  const nlohmann::json j = truth_to_json(t);
  EXPECT_EQ(j["format"], "kinrepair-truth");
  EXPECT_EQ(j["version"], 1);
  const Truth back = truth_from_json(j, "t.json");
  EXPECT_EQ(back.seed, 4u);
  EXPECT_EQ(back.frames, 600);
  EXPECT_EQ(back.labels, clean.labels);
  ASSERT_EQ(back.intervals.size(), c.intervals.size());
  for (std::size_t i = 0; i < back.intervals.size(); ++i) {
    EXPECT_EQ(back.intervals[i].marker, c.intervals[i].marker);
    EXPECT_EQ(back.intervals[i].first, c.intervals[i].first);
    EXPECT_EQ(back.intervals[i].last, c.intervals[i].last);
    EXPECT_EQ(back.intervals[i].kind, c.intervals[i].kind);
    EXPECT_EQ(back.intervals[i].bucket, c.intervals[i].bucket);
    EXPECT_EQ(back.intervals[i].partner, c.intervals[i].partner);
    EXPECT_EQ(back.intervals[i].source, c.intervals[i].source);
  }
  nlohmann::json bad = j;
  bad["version"] = 2;
  EXPECT_THROW(truth_from_json(bad, "t.json"), FileError);
  bad = j;
  bad["intervals"][0]["last"] = 100000;
  EXPECT_THROW(truth_from_json(bad, "t.json"), FileError);
  bad = j;
  bad["intervals"].push_back(bad["intervals"][0]);
  EXPECT_THROW(truth_from_json(bad, "t.json"), FileError);
  bad = j;
  bad["format"] = "something";
  EXPECT_THROW(truth_from_json(bad, "t.json"), FileError);
}

TEST(Corruption, TransplantsRealGapPatterns) {
  KINREPAIR_REQUIRE_DATA();
  const GapPatternLibrary library = GapPatternLibrary::load_default(testing::data_dir());
  ASSERT_GE(library.patterns.size(), 2u);
  const MarkerTake clean = walker(2400);
  CorruptionProfile p;
  p.gap_fraction = 0.05;
  p.transplant_share = 1.0;
  const Corruption c = corrupt_take(clean, p, 9, &library);
  long transplanted = 0;
  for (const CorruptedInterval& iv : c.intervals) {
    EXPECT_EQ(iv.kind, CorruptionKind::kGap);
    if (iv.source.rfind("transplant:", 0) == 0) transplanted += iv.length();
  }
  EXPECT_GE(transplanted, 0.05 * eligible_samples(clean));
  const Corruption again = corrupt_take(clean, p, 9, &library);
  EXPECT_TRUE(same(c.take, again.take));
}

}  // namespace
}  // namespace kinrepair
