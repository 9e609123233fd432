// Whether a subject fits a take: the check the repair makes before its outputs are written
// (docs/repair.md, "A subject that does not fit").
//
// A subject of another person, or of the same person with other markers, still solves every frame,
// only badly: the repair then marks most markers as far from the reference and rewrites them from
// that wrong body. The ordinary solve's lower-quartile marker distance (SolveSummary::
// marker_distance_q25) shows it: nearly every marker of such a solve is centimetres off, while a
// broken take's spikes, swaps and shifted markers are a minority of each frame's. Measured on the
// data's takes (docs/repair.md): 2-4 mm for a take's own subject, 8-9 mm for Holden's heavy
// corruption of it, 16-22 mm for another person's subject.
#pragma once

#include <string>

#include "kinrepair/solve/solver.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

struct SubjectFitOptions {
  // With the calibration's marker RMS c recorded in the subject: the distance must stay under
  // max(factor * c, c + margin_m).
  double factor = 1.5;
  double margin_m = 0.005;
  // Without it (hand-made or older subject files): under this many metres.
  double absolute_m = 0.012;
};

struct SubjectFit {
  bool fits = true;
  double marker_distance_q25_m = 0.0;  // of the solve that was checked
  double bound_m = 0.0;                // the bar it was held to
  bool from_calibration = false;       // the bar came from Subject::calibration_rms_m
  // One line: "the subject's solve of the take leaves a quarter of the markers 16.0 mm or more from it
  // (median frame), beyond the 13.0 mm its calibration allows".
  std::string describe() const;
};

// Holds `solve` (the ordinary solve of the take with `subject`) to the bar above.
SubjectFit check_subject_fit(const Subject& subject, const SolveSummary& solve, const SubjectFitOptions& options = {});

}  // namespace kinrepair
