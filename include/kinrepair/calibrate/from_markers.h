// Calibration of a subject from a marker take alone, starting from a template (calibrate/template.h).
//
// The template (e.g. "cmu41": the CMU 41-marker set on CMU subject 135) has the right topology and
// marker attachments but another person's proportions. From a sample of well-covered frames of THIS
// person's take it fits, jointly with the poses q_f of those frames,
//   - a scale k_b per bone: joint b's children's offsets and its end site are multiplied by k_b, and
//     so are the offsets of the markers riding on b (they sit along the segment); left/right pairs
//     ("lfemur" / "rfemur") share one scale by default;
//   - every attachment's offset z (skeleton units, in its joint's frame);
// keeping the template's lab rotation and scale (the root channels absorb the rest), by minimising
//   E = sum_f sum_valid m |skin(q_f)_m - y_fm|^2 + offset_regularisation * sum_a |s (z_a - k z0_a)|^2
//       + scale_regularisation * sum_b (k_b - 1)^2                                  (metres^2)
// with z0 the template offsets. Alternation, per round (see docs/calibration.md):
//   1. offsets by linear least squares given the poses (per marker, closed form);
//   2. bone scales by one damped Gauss-Newton step, the poses eliminated to first order (Schur
//      complement of the analytic pose Jacobian; numeric derivatives for the scales);
//   3. poses by solve_frame, warm-started (round 0: solve_take's robust cold start on every frame).
// Stops after max_rounds or when a round lowers E by less than `tolerance` (relative); the state
// with the lowest E is returned.
#pragma once

#include <string>
#include <vector>

#include "kinrepair/core/error.h"
#include "kinrepair/core/marker_take.h"
#include "kinrepair/solve/solver.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

struct MarkerCalibrateOptions {
  // Sample: the take is cut into sample_frames equal spans and each contributes its frame with the
  // most valid template markers (the earliest on ties), among frames where at least
  // min_valid_fraction of the matched markers are valid. Fewer than min_frames such frames: an Error.
  int sample_frames = 40;
  int min_frames = 10;
  double min_valid_fraction = 0.8;
  // At least this fraction of the template's markers must be found in the take (by label, subject
  // prefix ignored); missing ones keep the template's attachments.
  double min_matched_fraction = 0.5;

  bool symmetric = true;                // one scale per left/right pair of bones
  double scale_regularisation = 1e-3;   // metres^2 per (k - 1)^2
  double offset_regularisation = 1.0;   // per metre^2 of offset change: as one extra observation
  double min_scale = 0.6, max_scale = 1.6;

  int max_rounds = 30;
  double tolerance = 1e-3;  // relative decrease of E per round below which the rounds stop
  SolveOptions solve;       // pose solves (solve.num_threads for the cold starts)
  std::string name;         // Subject::name (empty: the template's)

  // Throws kinrepair::Error naming the first bad setting.
  void validate() const;
};

struct TemplateCalibrationReport {
  std::vector<std::string> labels;  // layout order
  std::vector<double> marker_rms;   // per layout marker over the sample frames, metres (0: no sample)
  std::vector<int> marker_samples;
  double rms = 0.0;                 // metres, over all valid samples of the sample frames
  double template_rms = 0.0;        // the same for the bare template (after round 0's poses)
  std::vector<int> frames;          // the sample frames (take indices)
  std::vector<std::string> joints;  // joint names
  std::vector<double> bone_scale;   // per joint (1 for joints without a scale)
  std::vector<double> cost;         // E after round 0, 1, ...
  int rounds = 0;
  bool converged = false;           // stopped by the tolerance
  int matched = 0;                  // template markers found in the take
  std::vector<std::string> missing; // template labels not in the take

  // Per-marker RMS table, then the bone scales (joints without a bone left out).
  std::string to_text() const;
};

struct TemplateCalibration {
  Subject subject;  // the template with scaled bones and fitted offsets
  TemplateCalibrationReport report;
};

// Calibrates (see the file comment). Throws kinrepair::Error for: invalid options or template,
// a take whose labels match fewer than min_matched_fraction of the template's markers (the message
// lists the missing ones), fewer than min_frames well-covered frames.
TemplateCalibration calibrate_from_markers(const MarkerTake& take, const Subject& template_subject,
                                         const MarkerCalibrateOptions& options = {});

}  // namespace kinrepair
