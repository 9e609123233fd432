// Marker-level gap fills: the fills users know from Vicon and Qualisys, and the paper's "naive polynomial".
//
// Each method fills the invalid runs ("gaps", see find_gaps) of each marker from the valid samples
// around them (linear, spline, quintic, polynomial), from other markers (pattern, rigid) or from the
// correlation structure of the whole take (pca). Every fill reads only the samples that were valid on
// input: a sample filled by the call is never used to fill another, so the result does not depend on
// the order of markers or gaps, and the same input always gives the same output. See docs/fill.md
// for each method, its options, its edge behaviour and measured accuracy and speed.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "kinrepair/core/marker_take.h"

namespace kinrepair {

enum class FillMethod { kLinear, kSpline, kQuintic, kPattern, kRigid, kPca, kPolynomial, kLocal };

// "linear", "spline", "quintic", "pattern", "rigid", "pca", "polynomial", "local".
std::string_view fill_method_name(FillMethod method);
// The method with this name (exact, lower case). Throws kinrepair::Error listing the valid names.
FillMethod parse_fill_method(std::string_view name);
// Every method, in the order of the enum.
std::span<const FillMethod> all_fill_methods();

struct FillOptions {
  // Gaps longer than this many frames are left unfilled (0 = any length).
  int max_gap_frames = 0;
  // Gaps that touch the first or last frame. false: left unfilled. true: linear, spline, quintic and
  // polynomial hold the nearest valid sample; pattern keeps the donor offset of the one border; rigid
  // uses the one border's transform; pca reconstructs them like any other frame.
  bool fill_edges = false;
  // pattern / rigid: donor marker indices to choose from (the target itself is ignored). Empty: every
  // other marker is a candidate. A donor must be valid on input over the gap and its two border frames.
  // pattern uses the best-scoring candidate (see donor_window_frames); rigid uses all the given donors
  // that qualify (at least 3), or with an empty list the rigid_auto_donors best-scoring candidates.
  std::vector<int> donors;

  // Automatic donor choice: candidates are scored by the standard deviation of their distance to the
  // target over the valid frames up to this many frames before and after the gap; the lowest wins
  // (ties: lower index).
  int donor_window_frames = 60;
  // rigid without explicit donors: how many donors to use (at least 3).
  int rigid_auto_donors = 3;
  // rigid: donors whose spread about their centroid (second singular value of the centred positions
  // at a border frame, metres) is below this are collinear and rejected.
  double rigid_min_spread = 0.005;

  // spline: not-a-knot cubic spline through up to this many valid samples on each side of the gap.
  int spline_border_frames = 10;
  // quintic: natural quintic spline (interpolating Woltring / GCVSPL, m = 3) through
  // min(gap / 2 + 5, quintic_max_border_frames) valid samples on each side.
  int quintic_max_border_frames = 100;
  // polynomial: least-squares polynomial of this degree per coordinate through up to
  // polynomial_border_frames valid samples on each side (degree lowered when fewer samples exist).
  int polynomial_degree = 3;
  int polynomial_border_frames = 10;

  // pca: Gloersen & Federolf 2016 (PredictMissingMarkers), strategy R2, with its defaults.
  double pca_weight_scale = 0.2;         // sigma of the distance weights exp(-d^2 / 2 sigma^2), metres (200 mm)
  double pca_missing_weight = 0.02;      // weight of the gapped marker's own columns
  double pca_distal_threshold = 0.5;     // gapped markers farther than this x mean distance are dropped
  double pca_min_cumulative_sv = 0.99;   // components kept up to this share of the singular values' sum
  int pca_min_complete_frames = 10;      // fewer frames with every kept marker valid: gap left unfilled
  // pca in fill_span (one span, not every gap): the principal components come from the frames up to
  // this many before and after the span (0 = the whole take). A window keeps a span's fill cheap on a
  // long take and its components those of the motion around it.
  int pca_span_window_frames = 0;
  // local: the marker in a frame of its three steadiest neighbours in view (chosen as rigid chooses its
  // donors), as a ridge regression on the shape of that frame and the local positions of the next
  // local_feature_markers neighbours, fitted on the frames where all of them and the marker were seen
  // (at most 2000, evenly thinned; within local_window_frames of the gap, 0 = the whole take), and moved
  // to meet the marker at the gap's borders (the offsets blended across it in the local frame). A local
  // model of the kind Tits, Tilmanne & Dutoit 2018 average: neighbours that are not one rigid body (a
  // wrist marker from the other wrist marker, the hand and the elbow) still place the marker as they
  // did in the rest of the take. local_ridge: the ridge weight per training frame on standardised features.
  int local_feature_markers = 3;
  double local_ridge = 1e-3;
  int local_window_frames = 0;
  // local: a rank per entry of `donors` (empty: none): neighbours are taken by rank first, steadiness
  // second. The repair ranks a marker's own bone first and the bones next to it second, so that a few
  // bad samples beside a gap (which can make a neighbour across a joint look steadier than one on the
  // same bone) do not choose the frame.
  std::vector<int> local_donor_rank;
};

// One gap of one marker and what happened to it.
struct FilledGap {
  int marker = 0;
  int first = 0;  // frame indices, 0-based, inclusive
  int last = 0;
  bool filled = false;
  std::string why_not;  // empty when filled, e.g. "longer than max_gap_frames (120)", "no donor valid over the gap"
  int length() const { return last - first + 1; }
};

struct FillReport {
  std::vector<FilledGap> gaps;  // every gap of every marker, by marker then frame
  int filled_samples = 0;
  int unfilled_samples = 0;
};

// Fills invalid samples of `take` in place (filled samples become valid) with `method`. Deterministic.
// Throws kinrepair::Error for options out of range (a donor index outside the take, negative counts).
FillReport fill_gaps(MarkerTake& take, FillMethod method, const FillOptions& options = {});

// Fills the frames [first, last] of `marker` as if they were one gap (the marker's own samples there
// are ignored; those around them are used as fill_gaps would), without changing `take`: the repair uses
// it to try a donor fill on an interval it has already filled another way. `filled` is false, with
// `why_not`, when the method cannot fill it (no donor valid over the span, a border frame missing and
// fill_edges off). pca decomposes the frames within options.pca_span_window_frames of the span, with every
// other gap as it is (fill_gaps decomposes each marker's gaps together). Throws kinrepair::Error for
// out-of-range frames.
struct SpanFill {
  bool filled = false;
  std::string why_not;
  std::vector<Eigen::Vector3d> positions;  // one per frame of the span when filled
};
SpanFill fill_span(const MarkerTake& take, int marker, int first, int last, FillMethod method,
                   const FillOptions& options = {});

// Cross-validation of a fill on the marker's own seen samples. A span as long as [first, last] just
// before it (side 0) or just after it (side 1), where `marker` is valid on every frame of the span and on
// the frame either side of it: the start frame of the nearest such span whose start lies at most
// search_lengths x (last - first + 1) frames further out than the adjacent one, or -1 when there is none.
// The repair looks further out because real occlusions come in bursts, so the adjacent span is often cut
// by another gap of the same marker.
int validation_span_start(const MarkerTake& take, int marker, int first, int last, int side, int search_lengths = 0);

// Mean error (metres) of fill_span(method) on those spans of both sides against the marker's seen
// positions there: the error the fill would make on [first, last]. -1 when no span qualifies or the
// method fills none. With replay_occlusion, the other markers missing at some frame of [first, last] are
// hidden too at the same frame of each span: a fill from other markers (pattern, rigid, pca) is then
// tried with only the markers it has on [first, last], not with neighbours that were lost with it.
double fill_validation_error(const MarkerTake& take, int marker, int first, int last, FillMethod method,
                             const FillOptions& options = {}, int search_lengths = 0, bool replay_occlusion = false);

}  // namespace kinrepair
