#include "kinrepair/synth/walker.h"

#include <gtest/gtest.h>

#include "kinrepair/core/error.h"

namespace kinrepair::synth {
namespace {

TEST(SynthWalker, SameSeedSameTakeOtherSeedOtherGaps) {
  WalkerOptions o;
  o.frames = 300;
  const MarkerTake a = make_walker_take(o);
  const MarkerTake b = make_walker_take(o);
  ASSERT_EQ(a.positions(), b.positions());
  ASSERT_EQ(a.valid_mask(), b.valid_mask());
  o.seed = 2;
  EXPECT_NE(make_walker_take(o).valid_mask(), a.valid_mask());
}

TEST(SynthWalker, MarkersRideRigidSegmentsAndGapsHitTheRequestedShare) {
  WalkerOptions o;
  o.frames = 600;
  o.noise_sigma = 0;
  o.gap_fraction = 0;
  const MarkerTake t = make_walker_take(o);
  // Head markers are on one rigid body: their distance never changes.
  const int lfhd = t.find_marker("LFHD"), rbhd = t.find_marker("RBHD");
  const double d0 = (t.position(0, lfhd) - t.position(0, rbhd)).norm();
  for (int f = 0; f < t.num_frames(); ++f) {
    EXPECT_NEAR((t.position(f, lfhd) - t.position(f, rbhd)).norm(), d0, 1e-12);
  }
  // The walker walks at the requested speed: the pelvis markers advance 1.3 m per second.
  const int lfwt = t.find_marker("LFWT");
  const double advance = t.position(120, lfwt).y() - t.position(0, lfwt).y();
  EXPECT_NEAR(advance, 1.3, 0.02);
  // Heights are those of a standing adult: head near 1.7 m, toes near the floor.
  EXPECT_NEAR(t.position(0, lfhd).z(), 1.72, 0.1);
  EXPECT_LT(t.position(0, t.find_marker("LTOE")).z(), 0.2);

  o.gap_fraction = 0.05;
  const MarkerTake g = make_walker_take(o);
  for (int m = 0; m < g.num_markers(); ++m) EXPECT_EQ(g.missing_frames(m), 30) << g.labels[m];
}

TEST(SynthWalker, RejectsBadOptions) {
  WalkerOptions o;
  o.frames = 0;
  EXPECT_THROW(make_walker_take(o), Error);
  o.frames = 10;
  o.rate = -1;
  EXPECT_THROW(make_walker_take(o), Error);
}

}  // namespace
}  // namespace kinrepair::synth
