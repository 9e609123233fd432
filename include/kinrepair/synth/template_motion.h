// A procedural motion on a subject's skeleton (the demo's and the repair benchmarks' ground truth).
//
// Made by our own code, so the demo take carries no licence strings: the root walks along the
// skeleton's forward axis (+Z of a Y-up CMU skeleton) with a slow turn and a small bob, the hips
// and knees swing in a gait cycle, the arms swing against the legs, and every other rotation channel
// drifts slowly within its limits. Values are clamped into each channel's limits.
#pragma once

#include <cstdint>

#include "kinrepair/skeleton/skeleton.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair::synth {

struct TemplateMotionOptions {
  int frames = 2400;
  double rate = 120.0;
  double walking_speed = 1.2;     // metres per second
  double stride_frequency = 0.9;  // gait cycles per second
  std::uint64_t seed = 1;         // phases of the slow drifts

  // Throws kinrepair::Error for frames < 1, rate <= 0 or non-finite values.
  void validate() const;
};

// Joints are recognised by CMU names (lfemur, ltibia, lhumerus, lradius and the r... twins); a
// skeleton without them still gets the root walk and the drifts. Needs subject.lab.scale > 0.
Motion make_template_motion(const Subject& subject, const TemplateMotionOptions& options = {});

}  // namespace kinrepair::synth
