// Invented data: repaired samples that nothing observed near them places (docs/repair.md,
// "Invented data").
//
// The repair fills from the kinematic reference; a fill is held by the marker's own observations
// at its borders and by the other markers the pose was solved from. Where neither is there the
// repaired sample is a guess, however smooth it looks: a marker never seen in the take gets a
// track made whole from the subject, and frames where the whole body was out of view get poses
// bridged over the gap. Such samples are counted here, per marker, so that the summary line, the
// JSON report and the HTML report can say so, and the CLI can refuse (repair --max-invented).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "kinrepair/core/marker_take.h"

namespace kinrepair {

struct InventedOptions {
  // A repaired sample is invented when the marker itself was not observed within this many seconds
  // before or after it (at least one frame) ...
  double window_s = 1.0;
  // ... or when fewer than this many markers of the take were observed in its frame (three points
  // are the least that place a rigid body).
  int min_frame_markers = 3;
};

struct InventedMarker {
  int column = 0;         // take column
  int frames = 0;         // invented samples of the marker
  double fraction = 0.0;  // frames / the take's frames
};

struct InventedSummary {
  std::vector<InventedMarker> markers;  // markers with at least one invented sample, by column
  std::size_t samples = 0;              // over all markers
  double max_fraction = 0.0;            // the largest InventedMarker::fraction (0 when none)
  int worst_column = -1;                // the take column of that marker, -1 when none
};

// The invented samples among `changed` (frame-major per take sample, 1 where the repair wrote it:
// RepairResult::changed) of a repair of `input` (the take as read, its validity the observations).
InventedSummary find_invented(const MarkerTake& input, const std::vector<std::uint8_t>& changed,
                              const InventedOptions& options = {});

}  // namespace kinrepair
