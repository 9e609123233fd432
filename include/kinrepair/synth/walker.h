// A synthetic marker take made by the project's own code: a procedural walker.
//
// Used as the built-in default take (README quick start, `kinrepair synth`) and by tests that need
// a take with known ground truth and no licence strings attached. Each body segment is a rigid
// body moved by a simple gait model (hips, knees, ankles, arm swing, pelvis bob) and carries a few
// markers with CMU-style labels, so rigid-body and pattern fills have real donors.
#pragma once

#include <cstdint>

#include "kinrepair/core/marker_take.h"

namespace kinrepair::synth {

struct WalkerOptions {
  int frames = 1200;            // number of frames
  double rate = 120.0;          // frames per second
  double walking_speed = 1.3;   // m/s along the lab +Y axis (Z is up)
  double stride_frequency = 0.9;  // gait cycles per second
  double noise_sigma = 0.0003;  // Gaussian sensor noise per coordinate, metres (0 = none)
  double gap_fraction = 0.03;   // fraction of samples removed as occlusion gaps (0 = none)
  int max_gap_frames = 90;      // gap lengths are uniform in [3, max_gap_frames]
  std::uint64_t seed = 1;       // every random draw (noise, gaps) comes from this seed

  // Throws kinrepair::Error when a value is out of range (frames < 1, rate <= 0, ...).
  void validate() const;
};

// Makes the take. The same options give the same take, bit for bit.
MarkerTake make_walker_take(const WalkerOptions& options = {});

}  // namespace kinrepair::synth
