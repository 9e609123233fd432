// A procedural motion on a subject's skeleton (the demo's and the repair benchmarks' ground truth).
//
// Made by our own code, so the demo take carries no licence strings: the root walks along the
// skeleton's forward axis (+Z of a Y-up CMU skeleton) with a slow turn and a small bob, the hips
// and knees swing in a gait cycle, the arms swing against the legs, and every other rotation channel
// drifts slowly within its limits. Values are clamped into each channel's limits.
#pragma once

#include <cstdint>

#include "kinrepair/core/marker_take.h"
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

// A motion of skeleton `from` (e.g. a CMU AMC with its ASF) as a motion of skeleton `to` (e.g. a
// template's): every channel of `to` takes the value of the channel with the same joint name and
// degree of freedom in `from`, 0 where `from` has none; root translations are scaled by the ratio of
// the leg lengths (the lfemur and ltibia bones: the offsets of ltibia and lfoot, both skeletons'
// own units, so the unit cancels; 1 when either skeleton lacks them), so that a shorter subject
// takes shorter steps. Values are clamped into `to`'s channel limits. Joint rotations keep their
// values, not their exact anatomy: skeletons whose bone axes differ (ASF `axis`) turn a little
// differently, which is fine for ground truth, since the truth is the result on `to`. The roots
// correspond whatever their names. Throws kinrepair::Error when the motion does not fit `from`, or
// when fewer than half of `to`'s channels find a source (other joint names, e.g. a BVH's
// "LeftUpLeg" for an ASF's "lfemur").
Motion retarget_by_name(const Skeleton& from, const Motion& motion, const Skeleton& to);

// The subject's markers on `motion` (skin_markers: every sample valid) with uniform noise of
// standard deviation noise_sigma metres per coordinate, drawn from `seed` alone (0: none); rate
// from the motion, source units mm (C3D written in millimetres). The demo's clean take and
// `kinrepair synth --template`. Throws kinrepair::Error for noise_sigma < 0 or a motion that does not
// fit the skeleton.
MarkerTake make_template_take(const Subject& subject, const Motion& motion, double noise_sigma, std::uint64_t seed);

}  // namespace kinrepair::synth
