// Private to src/fill: one gap to fill, its result, and the per-family fill functions.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "kinrepair/core/marker_take.h"
#include "kinrepair/fill/fill.h"

namespace kinrepair::fill_internal {

// A gap the method is asked to fill. The frames first - 1 (when first > 0) and last + 1 (when
// last + 1 < frames) are valid: a gap is a maximal invalid run.
struct GapJob {
  int marker = 0;
  int first = 0;
  int last = 0;
  bool has_before = false;  // first > 0
  bool has_after = false;   // last + 1 < frames
  int length() const { return last - first + 1; }
};

struct GapResult {
  bool filled = false;
  std::string why_not;
  std::vector<Eigen::Vector3d> positions;  // one per gap frame when filled
};

// linear, spline, quintic, polynomial: from the marker's own valid samples around the gap.
GapResult fill_interpolating(const MarkerTake& take, const GapJob& job, FillMethod method, const FillOptions& options);
// pattern and rigid: from donor markers valid over the gap.
GapResult fill_pattern(const MarkerTake& take, const GapJob& job, const FillOptions& options);
GapResult fill_rigid(const MarkerTake& take, const GapJob& job, const FillOptions& options);
// local: a regression in the frame of three neighbours valid over the gap (FillOptions::local_*).
GapResult fill_local(const MarkerTake& take, const GapJob& job, const FillOptions& options);
// pca: every job at once (one decomposition per gapped marker), results in the order of `jobs`.
std::vector<GapResult> fill_pca(const MarkerTake& take, const std::vector<GapJob>& jobs, const FillOptions& options);

// Standard deviation of the distance between markers a and b over the frames, up to `window` before
// the gap and `window` after it, where both are valid; +infinity with fewer than 2 such frames.
double distance_spread(const MarkerTake& take, int a, int b, const GapJob& job, int window);

}  // namespace kinrepair::fill_internal
