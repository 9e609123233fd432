#include "kinrepair/synth/template_motion.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "kinrepair/core/error.h"

namespace kinrepair::synth {

void TemplateMotionOptions::validate() const {
  if (frames < 1) throw Error(fmt::format("template motion: frames must be >= 1, got {}", frames));
  if (!(rate > 0) || !std::isfinite(rate)) throw Error("template motion: rate must be > 0");
  if (!std::isfinite(walking_speed) || !std::isfinite(stride_frequency)) throw Error("template motion: non-finite speed");
}

Motion make_template_motion(const Subject& subject, const TemplateMotionOptions& options) {
  options.validate();
  const Skeleton& sk = subject.skeleton;
  if (!(subject.lab.scale > 0)) throw Error("template motion: the subject's lab scale must be > 0");
  Motion m(options.frames, sk.num_channels(), 1.0 / options.rate);
  const double units_per_metre = 1.0 / subject.lab.scale;
  const double two_pi = 2.0 * std::numbers::pi;
  // Deterministic per-channel phases from the seed (a 64-bit LCG; no library distribution involved).
  std::uint64_t state = options.seed * 6364136223846793005ULL + 1442695040888963407ULL;
  std::vector<double> phase(static_cast<std::size_t>(sk.num_channels()));
  for (auto& p : phase) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    p = two_pi * static_cast<double>(state >> 11) / 9007199254740992.0;
  }
  auto joint_named = [&](const char* name) { return sk.find_joint(name); };
  const int lfemur = joint_named("lfemur"), rfemur = joint_named("rfemur"), ltibia = joint_named("ltibia"),
            rtibia = joint_named("rtibia"), lhumerus = joint_named("lhumerus"), rhumerus = joint_named("rhumerus"),
            lradius = joint_named("lradius"), rradius = joint_named("rradius");
  for (int f = 0; f < options.frames; ++f) {
    const double t = f / options.rate;
    const double gait = two_pi * options.stride_frequency * t;
    double* q = m.frame(f);
    for (int c = 0; c < sk.num_channels(); ++c) {
      const int j = sk.channel_joint(c);
      const Dof d = sk.channel_dof(c);
      double v = 0.0;
      if (j == 0) {
        // Root: walk along +Z with a slow heading change, a bob at twice the stride frequency.
        if (d == Dof::kTz) v = options.walking_speed * t * units_per_metre;
        if (d == Dof::kTy) v = 0.02 * std::cos(2 * gait) * units_per_metre;
        if (d == Dof::kRy) v = 0.25 * std::sin(0.2 * t);
      } else if (is_rotation(d)) {
        const bool flexion = d == Dof::kRx;
        if ((j == lfemur || j == rfemur) && flexion) {
          v = (j == lfemur ? -1 : 1) * 0.45 * std::sin(gait);
        } else if ((j == ltibia || j == rtibia) && flexion) {
          v = 0.6 * std::max(0.0, std::sin(gait + (j == ltibia ? 0.0 : std::numbers::pi) + 0.8));
        } else if ((j == lhumerus || j == rhumerus) && flexion) {
          v = (j == lhumerus ? 1 : -1) * 0.3 * std::sin(gait);
        } else if ((j == lradius || j == rradius) && flexion) {
          v = 0.4 + 0.15 * std::sin(gait);
        } else {
          v = 0.08 * std::sin(0.7 * t + phase[c]);  // slow drift
        }
      }
      const ChannelLimit& l = sk.channel_limit(c);
      q[c] = std::clamp(v, l.lo, l.hi);
    }
  }
  return m;
}

}  // namespace kinrepair::synth
