// Marker-level fills on synthetic trajectories with known answers.
#include "kinrepair/fill/fill.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <functional>

#include "kinrepair/core/error.h"
#include "kinrepair/eval/methods.h"

namespace kinrepair {
namespace {

using Trajectory = std::function<Eigen::Vector3d(int frame, int marker)>;

MarkerTake make_take(int frames, int markers, const Trajectory& p) {
  MarkerTake t(frames, markers);
  t.rate = 120;
  for (int m = 0; m < markers; ++m) t.labels[m] = "M" + std::to_string(m);
  for (int f = 0; f < frames; ++f)
    for (int m = 0; m < markers; ++m) t.set(f, m, p(f, m));
  return t;
}

void remove(MarkerTake& t, int marker, int first, int last) {
  for (int f = first; f <= last; ++f) t.set_valid(f, marker, false);
}

// Largest distance between `filled` and the truth over frames [first, last] of `marker`; every
// sample there must be valid.
double max_error(const MarkerTake& filled, const Trajectory& truth, int marker, int first, int last) {
  double e = 0;
  for (int f = first; f <= last; ++f) {
    EXPECT_TRUE(filled.valid(f, marker)) << "frame " << f;
    e = std::max(e, (filled.position(f, marker) - truth(f, marker)).norm());
  }
  return e;
}

// A rigid cluster of 4 markers (a head) rotating about a moving centre, plus `extra` markers on
// their own unrelated paths.
Trajectory rigid_cluster(int extra_seed = 0) {
  return [extra_seed](int f, int m) -> Eigen::Vector3d {
    const double t = f / 120.0;
    static const Eigen::Vector3d local[4] = {{0.08, 0.05, 0}, {0.08, -0.05, 0}, {-0.08, 0.06, 0.02}, {-0.07, -0.06, 0.03}};
    if (m < 4) {
      const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.9 * std::sin(1.3 * t), Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(0.4 * std::sin(2.1 * t + 0.3), Eigen::Vector3d::UnitX()))
                                    .toRotationMatrix();
      const Eigen::Vector3d c(0.5 * t, 0.2 * std::sin(t), 1.6 + 0.05 * std::sin(3 * t));
      return c + r * local[m];
    }
    return Eigen::Vector3d(std::sin(0.7 * t * m + extra_seed), std::cos(1.9 * t + m), 0.3 * m * std::sin(2.3 * t));
  };
}

TEST(Fill, NamesRoundTripAndUnknownNamesListTheValidOnes) {
  const std::vector<std::string> expected = {"linear", "spline", "quintic", "pattern", "rigid", "pca", "polynomial", "local"};
  ASSERT_EQ(all_fill_methods().size(), expected.size());
  for (std::size_t k = 0; k < expected.size(); ++k) {
    EXPECT_EQ(fill_method_name(all_fill_methods()[k]), expected[k]);
    EXPECT_EQ(parse_fill_method(expected[k]), all_fill_methods()[k]);
  }
  try {
    parse_fill_method("cubic");
    FAIL() << "no exception";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("cubic"), std::string::npos) << what;
    for (const auto& name : expected) EXPECT_NE(what.find(name), std::string::npos) << what;
  }
}

TEST(Fill, LinearMotionIsFilledExactlyByEveryInterpolatingMethod) {
  const Trajectory line = [](int f, int) { return Eigen::Vector3d(0.1 + 0.003 * f, -0.2 + 0.001 * f, 1.0 - 0.002 * f); };
  for (FillMethod method : {FillMethod::kLinear, FillMethod::kSpline, FillMethod::kQuintic, FillMethod::kPolynomial}) {
    MarkerTake t = make_take(300, 1, line);
    remove(t, 0, 100, 139);
    remove(t, 0, 150, 151);  // a second gap inside the border samples of the first
    const FillReport r = fill_gaps(t, method);
    EXPECT_EQ(r.filled_samples, 42) << fill_method_name(method);
    EXPECT_EQ(r.unfilled_samples, 0);
    EXPECT_LT(max_error(t, line, 0, 100, 151), 1e-9) << fill_method_name(method);
  }
}

TEST(Fill, SplinesAndPolynomialReproducePolynomialsOfTheirDegree) {
  const Trajectory cubic = [](int f, int) {
    const double s = (f - 150) / 100.0;
    return Eigen::Vector3d(0.3 * s * s * s - 0.2 * s, 0.5 * s * s, 1 + 0.1 * s * s * s);
  };
  const Trajectory quadratic = [](int f, int) {
    const double s = (f - 150) / 100.0;
    return Eigen::Vector3d(0.4 * s * s - 0.2 * s, -0.5 * s * s, 1 + s);
  };
  for (FillMethod method : {FillMethod::kSpline, FillMethod::kPolynomial}) {
    MarkerTake t = make_take(300, 1, cubic);
    remove(t, 0, 120, 179);
    fill_gaps(t, method);
    EXPECT_LT(max_error(t, cubic, 0, 120, 179), 1e-9) << fill_method_name(method);
  }
  // The natural quintic spline's polynomial part is of degree 2 (the null space of its f''' penalty).
  MarkerTake t = make_take(300, 1, quadratic);
  remove(t, 0, 120, 179);
  fill_gaps(t, FillMethod::kQuintic);
  EXPECT_LT(max_error(t, quadratic, 0, 120, 179), 1e-8);
  // A long gap: 2 x 100 border samples in the quintic's saddle system.
  MarkerTake l = make_take(900, 1, quadratic);
  remove(l, 0, 200, 599);
  fill_gaps(l, FillMethod::kQuintic);
  EXPECT_LT(max_error(l, quadratic, 0, 200, 599), 1e-7);
}

TEST(Fill, SmoothCurveIsFilledCloselyBySplines) {
  // A 1 Hz sine of 10 cm amplitude over a 0.25 s gap: the interpolating methods beat linear.
  const Trajectory wave = [](int f, int) { return Eigen::Vector3d(0.1 * std::sin(2 * M_PI * f / 120.0), 0, 1); };
  double errors[7] = {};
  for (FillMethod method : {FillMethod::kLinear, FillMethod::kSpline, FillMethod::kQuintic, FillMethod::kPolynomial}) {
    MarkerTake t = make_take(600, 1, wave);
    remove(t, 0, 300, 329);
    fill_gaps(t, method);
    errors[static_cast<int>(method)] = max_error(t, wave, 0, 300, 329);
  }
  EXPECT_GT(errors[0], 0.01);   // linear cuts the arc: > 1 cm
  EXPECT_LT(errors[1], 2e-3);   // spline
  EXPECT_LT(errors[2], 5e-4);   // quintic
  EXPECT_LT(errors[6], 5e-3);   // polynomial
}

TEST(Fill, RigidClusterIsFilledExactlyByRigid) {
  const Trajectory truth = rigid_cluster();
  {
    MarkerTake t = make_take(400, 8, truth);
    remove(t, 2, 100, 219);
    const FillReport r = fill_gaps(t, FillMethod::kRigid);  // automatic donors: the other head markers
    EXPECT_EQ(r.filled_samples, 120);
    EXPECT_LT(max_error(t, truth, 2, 100, 219), 1e-9);
  }
  {
    FillOptions o;
    o.donors = {0, 1, 3};
    MarkerTake t = make_take(400, 8, truth);
    remove(t, 2, 100, 219);
    fill_gaps(t, FillMethod::kRigid, o);
    EXPECT_LT(max_error(t, truth, 2, 100, 219), 1e-9);
  }
}

TEST(Fill, LocalFillsARigidClusterExactly) {
  // The cluster's other three markers are the frame; the unrelated markers' local positions, its
  // features, get no weight when the marker's own local position never changes.
  const Trajectory truth = rigid_cluster();
  MarkerTake t = make_take(400, 8, truth);
  remove(t, 2, 100, 219);
  const FillReport r = fill_gaps(t, FillMethod::kLocal);
  EXPECT_EQ(r.filled_samples, 120);
  EXPECT_LT(max_error(t, truth, 2, 100, 219), 1e-9);
}

TEST(Fill, LocalFollowsAMarkerThatSlidesWithAnotherOnTheBody) {
  // Marker 0 slides by s(t) along the body's z axis and marker 4 by 3 s(t), in a body that turns and
  // moves; markers 1-3 ride on the body around marker 0, square to the slide (so their distances to it
  // are the steadiest: they are the frame, marker 4 a feature). In that frame marker 0 sits at a linear
  // function of marker 4's place: the local fill is exact without ridge, a rigid fill is not.
  const Trajectory truth = [](int f, int m) -> Eigen::Vector3d {
    const double t = f / 120.0;
    const double slide = 0.02 * std::sin(2 * M_PI * 0.8 * t);
    static const Eigen::Vector3d body[5] = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}, {-0.1, -0.05, 0}, {0, 0, 0.15}};
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.9 * std::sin(1.3 * t), Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(0.4 * std::sin(2.1 * t + 0.3), Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    const Eigen::Vector3d c(0.5 * t, 0.2 * std::sin(t), 1.2);
    Eigen::Vector3d local = body[m];
    if (m == 0) local.z() += slide;
    if (m == 4) local.z() += 3 * slide;
    return c + r * local;
  };
  FillOptions exact;
  exact.local_ridge = 0;
  MarkerTake t = make_take(400, 5, truth);
  remove(t, 0, 150, 269);
  MarkerTake local = t, ridged = t, rigid = t;
  fill_gaps(local, FillMethod::kLocal, exact);
  EXPECT_LT(max_error(local, truth, 0, 150, 269), 1e-7);
  fill_gaps(ridged, FillMethod::kLocal);  // the default ridge shrinks the slide a little
  EXPECT_LT(max_error(ridged, truth, 0, 150, 269), 1e-3);
  fill_gaps(rigid, FillMethod::kRigid);
  EXPECT_GT(max_error(rigid, truth, 0, 150, 269), 0.01);
}

TEST(Fill, LocalTakesNeighboursByRankBeforeSteadiness) {
  // Marker 4 keeps a constant distance to marker 2 in the 60 frames either side of its gap (the window
  // the steadiness is measured in) and goes its own way everywhere else: by steadiness alone it is the
  // first of the frame's markers and the fill follows it off the body (by 6 mm here). Ranked below the cluster's own
  // markers (FillOptions::local_donor_rank, as the repair ranks a marker's own bone first) it is only a
  // feature, and the cluster places the marker exactly.
  const Trajectory cluster = rigid_cluster();
  const Trajectory truth = [&cluster](int f, int m) -> Eigen::Vector3d {
    if (m != 4) return cluster(f, m);
    const bool beside_gap = (f >= 40 && f < 100) || (f > 219 && f <= 279);
    if (beside_gap) return cluster(f, 2) + Eigen::Vector3d(0.3, 0, 0);
    return Eigen::Vector3d(std::sin(0.05 * f), 1.0 + std::cos(0.03 * f), 0.5 * std::sin(0.02 * f));
  };
  MarkerTake t = make_take(400, 5, truth);
  remove(t, 2, 100, 219);
  FillOptions steadiest;
  steadiest.donors = {0, 1, 3, 4};
  const SpanFill by_spread = fill_span(t, 2, 100, 219, FillMethod::kLocal, steadiest);
  ASSERT_TRUE(by_spread.filled) << by_spread.why_not;
  double worst = 0;
  for (int f = 100; f <= 219; ++f) worst = std::max(worst, (by_spread.positions[f - 100] - truth(f, 2)).norm());
  EXPECT_GT(worst, 0.003);  // mm off where the cluster alone is exact
  FillOptions ranked = steadiest;
  ranked.local_donor_rank = {0, 0, 0, 2};
  const SpanFill by_rank = fill_span(t, 2, 100, 219, FillMethod::kLocal, ranked);
  ASSERT_TRUE(by_rank.filled) << by_rank.why_not;
  for (int f = 100; f <= 219; ++f) EXPECT_LT((by_rank.positions[f - 100] - truth(f, 2)).norm(), 1e-6) << f;
  FillOptions mismatched = steadiest;
  mismatched.local_donor_rank = {0, 1};
  EXPECT_THROW(fill_gaps(t, FillMethod::kLocal, mismatched), Error);
}

TEST(Fill, LocalSaysWhyItCannotFill) {
  const Trajectory truth = rigid_cluster();
  {
    MarkerTake t = make_take(400, 3, truth);  // two neighbours: no frame
    remove(t, 0, 100, 150);
    const FillReport r = fill_gaps(t, FillMethod::kLocal);
    ASSERT_EQ(r.gaps.size(), 1u);
    EXPECT_FALSE(r.gaps[0].filled);
    EXPECT_NE(r.gaps[0].why_not.find("fewer than 3 neighbours"), std::string::npos) << r.gaps[0].why_not;
  }
  {
    MarkerTake t = make_take(40, 4, truth);  // too short a take to learn from
    remove(t, 0, 10, 25);
    const FillReport r = fill_gaps(t, FillMethod::kLocal);
    EXPECT_FALSE(r.gaps[0].filled);
    EXPECT_NE(r.gaps[0].why_not.find("too few frames"), std::string::npos) << r.gaps[0].why_not;
  }
  FillOptions bad;
  bad.local_ridge = -1;
  MarkerTake t = make_take(40, 4, truth);
  EXPECT_THROW(fill_gaps(t, FillMethod::kLocal, bad), Error);
}

TEST(Fill, PatternFollowsATranslatingDonorExactly) {
  const Trajectory truth = [](int f, int m) -> Eigen::Vector3d {
    const double t = f / 120.0;
    const Eigen::Vector3d c(std::sin(2 * t), 0.3 * std::cos(5 * t), 1 + 0.2 * std::sin(7 * t));  // curved path
    if (m == 0) return c;
    if (m == 1) return c + Eigen::Vector3d(0.1, 0.02, -0.05);  // same body, pure translation
    return Eigen::Vector3d(0.5 * std::sin(3 * t + m), 0.4 * std::cos(t * m), 1.0);  // unrelated
  };
  MarkerTake t = make_take(400, 5, truth);
  remove(t, 1, 150, 249);
  fill_gaps(t, FillMethod::kPattern);  // the donor with the steadiest distance is marker 0
  EXPECT_LT(max_error(t, truth, 1, 150, 249), 1e-12);
  // An explicit donor list restricts the choice.
  MarkerTake u = make_take(400, 5, truth);
  remove(u, 1, 150, 249);
  FillOptions o;
  o.donors = {3};
  fill_gaps(u, FillMethod::kPattern, o);
  EXPECT_GT(max_error(u, truth, 1, 150, 249), 0.05);
}

TEST(Fill, SpanFillIgnoresTheMarkersOwnSamplesAndLeavesTheTakeAlone) {
  // The repair's donor check fills an interval whose samples are present (its own fill's): fill_span must
  // give what fill_gaps gives for the same frames as a gap, and change nothing.
  const Trajectory truth = rigid_cluster();
  const MarkerTake t = make_take(400, 8, truth);
  MarkerTake moved = t;
  for (int f = 100; f <= 219; ++f) moved.position(f, 2) += Eigen::Vector3d(0.3, 0, 0);  // garbage inside: unused
  const SpanFill r = fill_span(moved, 2, 100, 219, FillMethod::kRigid);
  ASSERT_TRUE(r.filled) << r.why_not;
  ASSERT_EQ(r.positions.size(), 120u);
  for (int f = 100; f <= 219; ++f) EXPECT_LT((r.positions[f - 100] - truth(f, 2)).norm(), 1e-9);
  EXPECT_EQ(moved.position(150, 2), t.position(150, 2) + Eigen::Vector3d(0.3, 0, 0));
  MarkerTake gapped = t;
  remove(gapped, 2, 100, 219);
  fill_gaps(gapped, FillMethod::kSpline);
  const SpanFill s = fill_span(moved, 2, 100, 219, FillMethod::kSpline);
  ASSERT_TRUE(s.filled);
  for (int f = 100; f <= 219; ++f) EXPECT_EQ(s.positions[f - 100], gapped.position(f, 2));
  // A border frame missing: not filled, said why; an edge span needs fill_edges; bad frames throw.
  MarkerTake holed = t;
  holed.set_valid(99, 2, false);
  EXPECT_FALSE(fill_span(holed, 2, 100, 219, FillMethod::kRigid).filled);
  EXPECT_FALSE(fill_span(t, 2, 0, 50, FillMethod::kRigid).filled);
  FillOptions edges;
  edges.fill_edges = true;
  EXPECT_TRUE(fill_span(t, 2, 0, 50, FillMethod::kRigid, edges).filled);
  EXPECT_THROW(fill_span(t, 2, 300, 400, FillMethod::kRigid), Error);
  EXPECT_THROW(fill_span(t, 9, 100, 219, FillMethod::kRigid), Error);
}

// Markers 0..4 move with three latent signals (each marker its own mix) on top of a common drift,
// as markers of one body do; marker 5 is a fixed affine combination of them (weights summing to 1,
// so it drifts with the subject as a real marker does). The data have rank 3 about their mean.
Trajectory combination() {
  return [](int f, int m) -> Eigen::Vector3d {
    const double t = f / 120.0;
    const double s1 = std::sin(1.1 * t), s2 = std::cos(0.7 * t + 0.3), s3 = std::sin(2.3 * t + 1);
    auto base = [&](int k) {
      const Eigen::Vector3d c(0.3 * k, 0.1 * k * k, 1 + 0.05 * k), a(0.1, 0.05 * k, 0.02), b(0.03 * k, 0.1, -0.04),
          d(0.05, -0.02 * k, 0.08 - 0.01 * k);
      return Eigen::Vector3d(c + s1 * a + s2 * b + s3 * d + Eigen::Vector3d(0.5 * t, 0, 0));
    };
    if (m < 5) return base(m);
    return Eigen::Vector3d(0.4 * base(0) + 0.3 * base(1) - 0.2 * base(2) + 0.5 * base(3));
  };
}

TEST(Fill, PcaRecoversAMarkerThatIsALinearCombinationOfOthers) {
  const Trajectory truth = combination();
  MarkerTake t = make_take(1200, 6, truth);
  remove(t, 5, 500, 739);  // 2 s
  const FillReport r = fill_gaps(t, FillMethod::kPca);
  ASSERT_EQ(r.gaps.size(), 1u);
  EXPECT_TRUE(r.gaps[0].filled) << r.gaps[0].why_not;
  // Not to machine precision: the method weights the gapped marker's own columns by 0.02 rather
  // than dropping them, so its principal axes differ slightly from those of the other markers.
  const double error = max_error(t, truth, 5, 500, 739);
  EXPECT_LT(error, 5e-4);
  // The residual error comes from that weight w and shrinks as w^2.
  MarkerTake u = make_take(1200, 6, truth);
  remove(u, 5, 500, 739);
  FillOptions o;
  o.pca_missing_weight = 0.002;
  fill_gaps(u, FillMethod::kPca, o);
  std::printf("pca error %.3g m with weight 0.02, %.3g m with 0.002\n", error, max_error(u, truth, 5, 500, 739));
  EXPECT_LT(max_error(u, truth, 5, 500, 739), error / 50);
}

TEST(Fill, PcaFillsSeveralGappedMarkersIncludingOverlappingGaps) {
  const Trajectory truth = combination();
  MarkerTake t = make_take(1200, 6, truth);
  remove(t, 5, 500, 739);
  remove(t, 0, 600, 799);  // overlaps marker 5's gap: each is reconstructed without the other
  remove(t, 2, 100, 199);
  const FillReport r = fill_gaps(t, FillMethod::kPca);
  ASSERT_EQ(r.gaps.size(), 3u);
  for (const auto& g : r.gaps) EXPECT_TRUE(g.filled) << g.marker << ": " << g.why_not;
  // Any two markers carry the three latent signals, so each gapped marker is predictable from the rest.
  EXPECT_LT(max_error(t, truth, 5, 500, 739), 1e-3);
  EXPECT_LT(max_error(t, truth, 0, 600, 799), 1e-3);
  EXPECT_LT(max_error(t, truth, 2, 100, 199), 1e-3);
}

TEST(Fill, SpanPcaIsTheGapFillOfItsWindow) {
  // fill_span(pca) of a span whose samples are present gives what fill_gaps gives for the same frames as
  // a gap: of the whole take by default, of the frames within pca_span_window_frames with a window.
  const Trajectory truth = combination();
  MarkerTake t = make_take(1200, 6, truth);
  remove(t, 1, 100, 199);  // another gap, left as it is
  MarkerTake moved = t;
  for (int f = 500; f <= 739; ++f) moved.position(f, 5) += Eigen::Vector3d(0.3, 0, 0);  // unused
  MarkerTake gapped = t;
  remove(gapped, 5, 500, 739);
  MarkerTake whole = gapped;
  fill_gaps(whole, FillMethod::kPca);
  const SpanFill r = fill_span(moved, 5, 500, 739, FillMethod::kPca);
  ASSERT_TRUE(r.filled) << r.why_not;
  ASSERT_EQ(r.positions.size(), 240u);
  for (int f = 500; f <= 739; ++f) EXPECT_EQ(r.positions[f - 500], whole.position(f, 5)) << f;
  EXPECT_LT(max_error(whole, truth, 5, 500, 739), 5e-4);
  EXPECT_FALSE(moved.valid(150, 1));
  EXPECT_EQ(moved.position(600, 5), t.position(600, 5) + Eigen::Vector3d(0.3, 0, 0));
  // Window of 100 frames: frames 400..839 alone (marker 1's gap is outside them).
  MarkerTake part(440, 6);
  part.rate = t.rate;
  part.labels = t.labels;
  for (int f = 400; f < 840; ++f)
    for (int m = 0; m < 6; ++m)
      if (gapped.valid(f, m)) part.set(f - 400, m, gapped.position(f, m));
  fill_gaps(part, FillMethod::kPca);
  FillOptions o;
  o.pca_span_window_frames = 100;
  const SpanFill w = fill_span(moved, 5, 500, 739, FillMethod::kPca, o);
  ASSERT_TRUE(w.filled) << w.why_not;
  for (int f = 500; f <= 739; ++f) EXPECT_EQ(w.positions[f - 500], part.position(f - 400, 5)) << f;
  o.pca_span_window_frames = -1;
  EXPECT_THROW(fill_span(moved, 5, 500, 739, FillMethod::kPca, o), Error);
}

TEST(Fill, ValidationWithTheOcclusionReplayedHidesTheMarkersLostTogether) {
  // Marker 5 carries a motion of its own that only marker 6 (rigidly beside it) shares. Both are lost
  // together on frames 500..619: the PCA fill of marker 5 from markers 0..4 misses that motion. Tried
  // beside the gap with marker 6 in view, PCA predicts marker 5 from it and validates far too well;
  // with the occlusion replayed (marker 6 hidden there too) it validates as badly as it really fills.
  const Trajectory base = combination();
  const Trajectory truth = [&](int f, int m) -> Eigen::Vector3d {
    if (m < 5) return base(f, m);
    const Eigen::Vector3d own = 0.03 * std::sin(3.7 * f / 120.0) * Eigen::Vector3d(1, 0.5, -0.3);
    return base(f, 5) + own + (m == 6 ? Eigen::Vector3d(0.05, 0, 0) : Eigen::Vector3d::Zero());
  };
  MarkerTake t = make_take(1200, 7, truth);
  remove(t, 5, 500, 619);
  remove(t, 6, 500, 619);
  MarkerTake filled = t;
  fill_gaps(filled, FillMethod::kPca);
  double real = 0;
  for (int f = 500; f <= 619; ++f) real += (filled.position(f, 5) - truth(f, 5)).norm() / 120;
  const double optimistic = fill_validation_error(t, 5, 500, 619, FillMethod::kPca);
  const double replayed = fill_validation_error(t, 5, 500, 619, FillMethod::kPca, {}, 0, true);
  std::printf("pca: real %.4f m, validated %.4f m, with the occlusion replayed %.4f m\n", real, optimistic, replayed);
  EXPECT_GT(real, 0.01);
  EXPECT_LT(optimistic, 0.2 * real);
  EXPECT_GT(replayed, 0.5 * real);
  EXPECT_LT(replayed, 2 * real);
  // The marker's own spline reads only its own samples: replaying changes nothing.
  EXPECT_EQ(fill_validation_error(t, 5, 500, 619, FillMethod::kSpline, {}, 0, true),
            fill_validation_error(t, 5, 500, 619, FillMethod::kSpline));
}

// A direct translation of PredictMissingMarkers (strategy R2) on the full matrices, with SVDs and the
// zeroed columns left in, to check the implementation's shortcuts (eigen-decomposition of the Gram
// matrix, dropped columns, shared moments). Fills every gap of every marker.
MarkerTake reference_pca(const MarkerTake& in, const FillOptions& o) {
  const int n = in.num_frames(), m = in.num_markers(), cols = 3 * m;
  const double nan = std::nan("");
  Eigen::MatrixXd x(n, cols);
  std::vector<bool> gapped(m);
  for (int j = 0; j < m; ++j) gapped[j] = in.missing_frames(j) > 0;
  for (int f = 0; f < n; ++f) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    int count = 0;
    for (int j = 0; j < m; ++j)
      if (!gapped[j]) mean += in.position(f, j), ++count;
    mean /= count;
    for (int j = 0; j < m; ++j)
      for (int c = 0; c < 3; ++c) x(f, 3 * j + c) = in.valid(f, j) ? in.position(f, j)(c) - mean(c) : nan;
  }
  auto dist = [&](int i, int j) {
    double sum = 0;
    int count = 0;
    for (int f = 0; f < n; ++f)
      if (in.valid(f, i) && in.valid(f, j)) sum += (x.row(f).segment<3>(3 * i) - x.row(f).segment<3>(3 * j)).norm(), ++count;
    return sum / count;
  };
  auto row_complete = [](const Eigen::MatrixXd& a, int r) { return !a.row(r).hasNaN(); };
  MarkerTake out = in;
  for (int i = 0; i < m; ++i) {
    if (!gapped[i]) continue;
    std::vector<double> d(m);
    double mean_d = 0;
    for (int j = 0; j < m; ++j) mean_d += (d[j] = dist(i, j)) / m;
    Eigen::MatrixXd r = x;
    for (int j = 0; j < m; ++j)
      if (j != i && gapped[j] && d[j] > o.pca_distal_threshold * mean_d) r.middleCols(3 * j, 3).setZero();
    std::vector<int> gap_rows, complete_rows;
    for (int f = 0; f < n; ++f)
      if (!in.valid(f, i)) gap_rows.push_back(f);
    for (int j = 0; j < m; ++j)
      if (j != i && gapped[j])
        for (int f : gap_rows)
          if (std::isnan(r(f, 3 * j))) {
            r.middleCols(3 * j, 3).setZero();
            break;
          }
    for (int f = 0; f < n; ++f)
      if (row_complete(r, f)) complete_rows.push_back(f);
    Eigen::RowVectorXd w(cols);
    for (int j = 0; j < m; ++j)
      w.segment<3>(3 * j).setConstant(j == i ? o.pca_missing_weight
                                             : std::exp(-d[j] * d[j] / (2 * o.pca_weight_scale * o.pca_weight_scale)));
    Eigen::MatrixXd nn = r(complete_rows, Eigen::all);
    Eigen::MatrixXd n0 = nn;
    n0.middleCols(3 * i, 3).setZero();
    const Eigen::RowVectorXd mean_n = nn.colwise().mean(), mean_0 = n0.colwise().mean();
    Eigen::RowVectorXd sd = ((nn.rowwise() - mean_n).colwise().squaredNorm() / nn.rows()).cwiseSqrt();
    for (int c = 0; c < cols; ++c)
      if (sd(c) == 0) sd(c) = 1;
    Eigen::MatrixXd m0 = r(gap_rows, Eigen::all);
    m0.middleCols(3 * i, 3).setZero();
    auto normalise = [&](Eigen::MatrixXd a, const Eigen::RowVectorXd& mu) {
      return Eigen::MatrixXd(((a.rowwise() - mu).array().rowwise() / sd.array()).rowwise() * w.array());
    };
    m0 = normalise(m0, mean_0);
    nn = normalise(nn, mean_n);
    n0 = normalise(n0, mean_0);
    // "Without the gap columns": the published code zeroes them, which leaves its axes beyond the
    // rank of N0 to whatever null vectors its SVD returns (with parts in the gap columns); like the
    // implementation, this removes the columns and pads the axes with zeros there.
    std::vector<int> others;
    for (int c = 0; c < cols; ++c)
      if (c / 3 != i) others.push_back(c);
    const double scale = 1 / std::sqrt(nn.rows() - 1.0);
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(nn * scale, Eigen::ComputeThinV);
    Eigen::JacobiSVD<Eigen::MatrixXd> svd0(n0(Eigen::all, others) * scale, Eigen::ComputeThinV);
    auto count_for = [&](const Eigen::VectorXd& sv) {
      double sum = 0;
      for (int k = 0; k < sv.size(); ++k)
        if ((sum += sv(k)) >= o.pca_min_cumulative_sv * sv.sum()) return k + 1;
      return static_cast<int>(sv.size());
    };
    const int k = std::max(count_for(svd.singularValues()), count_for(svd0.singularValues()));
    const Eigen::MatrixXd pc = svd.matrixV().leftCols(k);
    Eigen::MatrixXd pc0 = Eigen::MatrixXd::Zero(cols, k);
    pc0(others, Eigen::all) = svd0.matrixV().leftCols(k);
    for (int a = 0; a < k; ++a)  // the implementation's sign convention (see pca.cc)
      if (pc.col(a).dot(pc0.col(a)) < 0) pc0.col(a) *= -1;
    const Eigen::MatrixXd t = pc.transpose() * pc0;
    const Eigen::MatrixXd rec = m0 * pc0 * t * pc.transpose();
    for (std::size_t g = 0; g < gap_rows.size(); ++g) {
      const int f = gap_rows[g];
      Eigen::Vector3d centre = Eigen::Vector3d::Zero();
      int count = 0;
      for (int j = 0; j < m; ++j)
        if (!gapped[j]) centre += in.position(f, j), ++count;
      centre /= count;
      Eigen::Vector3d p;
      for (int c = 0; c < 3; ++c) p(c) = mean_n(3 * i + c) + rec(g, 3 * i + c) * sd(3 * i + c) / w(3 * i + c);
      out.set(f, i, p + centre);
    }
  }
  return out;
}

TEST(Fill, PcaMatchesADirectTranslationOfPredictMissingMarkers) {
  // Eight markers with independent-looking paths (full rank, so truncation at 99 % matters); marker 7
  // is far from the rest (dropped as distal when gapped); gaps in four markers, two overlapping.
  const Trajectory paths = [](int f, int m) -> Eigen::Vector3d {
    const double t = f / 120.0;
    const double far = m >= 6 ? 3.0 : 0.0;
    return Eigen::Vector3d(far + 0.3 * m + 0.2 * std::sin(1.1 * t + m) + 0.5 * t,
                           0.1 * m + 0.15 * std::cos(0.7 * t * (m + 1)), 1 + 0.1 * std::sin(2.3 * t + 0.5 * m));
  };
  MarkerTake t = make_take(900, 8, paths);
  remove(t, 1, 300, 419);
  remove(t, 2, 380, 500);  // overlaps marker 1
  remove(t, 4, 600, 659);
  remove(t, 7, 100, 199);
  const MarkerTake expected = reference_pca(t, {});
  const FillReport r = fill_gaps(t, FillMethod::kPca);
  for (const auto& g : r.gaps) {
    ASSERT_TRUE(g.filled) << g.marker << ": " << g.why_not;
    for (int f = g.first; f <= g.last; ++f)
      EXPECT_LT((t.position(f, g.marker) - expected.position(f, g.marker)).norm(), 1e-9) << g.marker << " " << f;
  }
}

TEST(Fill, EdgeGapsAreLeftUnlessAskedAndThenFilledByEachMethodsRule) {
  const Trajectory truth = rigid_cluster();
  for (FillMethod method : all_fill_methods()) {
    MarkerTake t = make_take(300, 8, truth);
    remove(t, 2, 0, 29);
    remove(t, 1, 280, 299);
    const FillReport off = [&] {
      MarkerTake c = t;
      return fill_gaps(c, method);
    }();
    ASSERT_EQ(off.gaps.size(), 2u);
    EXPECT_FALSE(off.gaps[0].filled);
    EXPECT_EQ(off.gaps[0].why_not, "touches the last frame (fill_edges is off)");  // marker 1 comes first
    EXPECT_EQ(off.gaps[1].why_not, "touches the first frame (fill_edges is off)");
    EXPECT_EQ(off.unfilled_samples, 50);

    FillOptions o;
    o.fill_edges = true;
    const FillReport on = fill_gaps(t, method, o);
    for (const auto& g : on.gaps) EXPECT_TRUE(g.filled) << fill_method_name(method) << ": " << g.why_not;
    if (method == FillMethod::kRigid || method == FillMethod::kLocal) {  // one border's frame or offset
      EXPECT_LT(max_error(t, truth, 2, 0, 29), 1e-9);
      EXPECT_LT(max_error(t, truth, 1, 280, 299), 1e-9);
    } else if (method != FillMethod::kPattern && method != FillMethod::kPca) {
      for (int f = 0; f < 30; ++f) EXPECT_EQ(t.position(f, 2), truth(30, 2));  // held
    }
  }
}

TEST(Fill, GapsLongerThanMaxGapAreLeft) {
  const Trajectory truth = rigid_cluster();
  for (FillMethod method : all_fill_methods()) {
    MarkerTake t = make_take(400, 8, truth);
    remove(t, 0, 100, 159);  // 60 frames
    remove(t, 0, 200, 210);  // 11 frames
    FillOptions o;
    o.max_gap_frames = 20;
    const FillReport r = fill_gaps(t, method, o);
    ASSERT_EQ(r.gaps.size(), 2u);
    EXPECT_FALSE(r.gaps[0].filled);
    EXPECT_EQ(r.gaps[0].why_not, "longer than max_gap_frames (20)");
    EXPECT_TRUE(r.gaps[1].filled) << fill_method_name(method) << ": " << r.gaps[1].why_not;
    EXPECT_EQ(r.filled_samples, 11);
    EXPECT_EQ(r.unfilled_samples, 60);
    for (int f = 100; f <= 159; ++f) EXPECT_FALSE(t.valid(f, 0));
  }
}

TEST(Fill, NeverValidMarkerIsReportedAndTouchesNothing) {
  const Trajectory truth = rigid_cluster();
  for (FillMethod method : all_fill_methods()) {
    MarkerTake t = make_take(200, 8, truth);
    remove(t, 3, 0, 199);
    remove(t, 0, 50, 59);
    FillOptions o;
    o.fill_edges = true;
    const FillReport r = fill_gaps(t, method, o);
    ASSERT_EQ(r.gaps.size(), 2u);
    EXPECT_TRUE(r.gaps[0].filled) << fill_method_name(method) << ": " << r.gaps[0].why_not;
    EXPECT_FALSE(r.gaps[1].filled);
    EXPECT_EQ(r.gaps[1].why_not, "marker never valid");
    EXPECT_EQ(t.missing_frames(3), 200);
    EXPECT_EQ(r.unfilled_samples, 200);
  }
}

TEST(Fill, WithoutDonorsPatternAndRigidSayWhy) {
  const Trajectory truth = rigid_cluster();
  MarkerTake t = make_take(200, 4, truth);
  remove(t, 0, 50, 59);
  for (int m = 1; m < 4; ++m) remove(t, m, 55, 55);  // every other marker drops out inside the gap
  for (FillMethod method : {FillMethod::kPattern, FillMethod::kRigid}) {
    MarkerTake c = t;
    const FillReport r = fill_gaps(c, method);
    EXPECT_FALSE(r.gaps[0].filled);
    EXPECT_EQ(r.gaps[0].why_not, "no donor valid over the gap");
  }
  // Rigid with only two good donors.
  MarkerTake u = make_take(200, 4, truth);
  remove(u, 0, 50, 59);
  remove(u, 3, 45, 65);
  const FillReport r = fill_gaps(u, FillMethod::kRigid);
  EXPECT_FALSE(r.gaps[0].filled);
  EXPECT_EQ(r.gaps[0].why_not, "fewer than 3 donors valid over the gap (2)");
  // Explicit donors that are all gapped.
  MarkerTake w = make_take(200, 4, truth);
  remove(w, 0, 50, 59);
  remove(w, 3, 45, 65);
  FillOptions o;
  o.donors = {3};
  EXPECT_EQ(fill_gaps(w, FillMethod::kPattern, o).gaps[0].why_not, "none of the given donors is valid over the gap");
}

TEST(Fill, ValidSamplesStayAsTheyAreAndTheResultIsDeterministic) {
  const Trajectory truth = combination();
  MarkerTake t = make_take(600, 6, truth);
  remove(t, 5, 200, 259);
  remove(t, 1, 220, 300);
  remove(t, 3, 10, 12);
  for (FillMethod method : all_fill_methods()) {
    MarkerTake a = t, b = t;
    fill_gaps(a, method);
    fill_gaps(b, method);
    for (int f = 0; f < t.num_frames(); ++f)
      for (int m = 0; m < t.num_markers(); ++m) {
        if (t.valid(f, m)) EXPECT_EQ(a.position(f, m), t.position(f, m));
        EXPECT_EQ(a.valid(f, m), b.valid(f, m));
        if (a.valid(f, m)) EXPECT_EQ(a.position(f, m), b.position(f, m)) << fill_method_name(method);
      }
    // The harness adapter does the same on a copy.
    const RepairMethodPtr rm = make_fill_repair_method(method);
    EXPECT_EQ(rm->name(), fill_method_name(method));
    const MarkerTake c = rm->repair(t, {});
    EXPECT_EQ(c.valid_mask(), a.valid_mask());
    EXPECT_EQ(c.positions(), a.positions());
  }
}

TEST(Fill, ValidationSpansAreTheNearestSeenSpansBesideTheInterval) {
  // One marker on x = c f^2; the interval [100, 109] (10 frames).
  const double c = 1e-3;
  MarkerTake t = make_take(200, 1, [c](int f, int) { return Eigen::Vector3d(c * f * f, 0, 0); });
  EXPECT_EQ(validation_span_start(t, 0, 100, 109, 0), 89);   // [89, 98], seen on 88..99
  EXPECT_EQ(validation_span_start(t, 0, 100, 109, 1), 111);  // [111, 120], seen on 110..121
  // Another gap at frame 95 cuts the span before: none next to it, the nearest one 5 frames out.
  remove(t, 0, 95, 95);
  EXPECT_EQ(validation_span_start(t, 0, 100, 109, 0), -1);
  EXPECT_EQ(validation_span_start(t, 0, 100, 109, 0, 1), 84);  // [84, 93], seen on 83..94
  EXPECT_EQ(validation_span_start(t, 0, 100, 109, 1, 1), 111);
  // No room beside the clip's ends.
  EXPECT_EQ(validation_span_start(t, 0, 185, 194, 1, 3), -1);
  EXPECT_EQ(validation_span_start(t, 0, 5, 14, 0, 3), -1);
  // Linear interpolation over a span of 10 frames of c f^2 misses by c i (11 - i) at its i-th frame,
  // 22 c on average, whichever span it is tried on.
  EXPECT_NEAR(fill_validation_error(t, 0, 100, 109, FillMethod::kLinear, {}, 1), 22 * c, 1e-12);
  EXPECT_NEAR(fill_validation_error(t, 0, 100, 109, FillMethod::kSpline, {}, 1), 0, 1e-9);  // a cubic has it exactly
  EXPECT_NEAR(fill_validation_error(t, 0, 100, 109, FillMethod::kLinear), 22 * c, 1e-12);  // the span after alone
  remove(t, 0, 115, 115);
  EXPECT_EQ(fill_validation_error(t, 0, 100, 109, FillMethod::kLinear), -1.0);
}

TEST(Fill, BadOptionsAreRejected) {
  MarkerTake t = make_take(50, 3, rigid_cluster());
  FillOptions o;
  o.donors = {7};
  EXPECT_THROW(fill_gaps(t, FillMethod::kPattern, o), Error);
  o = {};
  o.max_gap_frames = -1;
  EXPECT_THROW(fill_gaps(t, FillMethod::kLinear, o), Error);
  o = {};
  o.rigid_auto_donors = 2;
  EXPECT_THROW(fill_gaps(t, FillMethod::kRigid, o), Error);
}

}  // namespace
}  // namespace kinrepair
