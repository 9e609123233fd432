#include "kinrepair/synth/template_motion.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "kinrepair/core/error.h"
#include "kinrepair/subject/skinning.h"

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

namespace {

// lfemur + ltibia bone lengths (skeleton units), 0 when the skeleton lacks the joints.
double leg_length(const Skeleton& sk) {
  const int tibia = sk.find_joint("ltibia"), foot = sk.find_joint("lfoot");
  if (tibia < 0 || foot < 0) return 0.0;
  return sk.joint(tibia).offset.norm() + sk.joint(foot).offset.norm();
}

}  // namespace

Motion retarget_by_name(const Skeleton& from, const Motion& motion, const Skeleton& to) {
  if (motion.num_channels != from.num_channels() ||
      motion.values.size() != static_cast<std::size_t>(motion.num_frames) * static_cast<std::size_t>(motion.num_channels))
    throw Error(fmt::format("retarget: the motion has {} channels, its skeleton {}", motion.num_channels,
                            from.num_channels()));
  // Source channel of each target channel, -1 for none.
  std::vector<int> source(static_cast<std::size_t>(to.num_channels()), -1);
  int matched = 0;
  for (int c = 0; c < to.num_channels(); ++c) {
    // The roots correspond whatever their names ("root", "Hips").
    const int j = to.channel_joint(c) == 0 ? 0 : from.find_joint(to.joint(to.channel_joint(c)).name);
    if (j < 0) continue;
    const Joint& fj = from.joint(j);
    for (int k = 0; k < fj.num_channels(); ++k)
      if (fj.channels[static_cast<std::size_t>(k)] == to.channel_dof(c)) source[static_cast<std::size_t>(c)] = fj.first_channel + k;
    matched += source[static_cast<std::size_t>(c)] >= 0 ? 1 : 0;
  }
  // Other joint names (a BVH's "LeftUpLeg" for an ASF's "lfemur") would give a motionless body.
  if (2 * matched < to.num_channels())
    throw Error(fmt::format("retarget: only {} of the {} channels of the target skeleton have a channel of the same "
                            "joint name and degree of freedom in the motion (joints are matched by name, e.g. "
                            "'{}')",
                            matched, to.num_channels(), to.num_joints() > 1 ? to.joint(1).name : to.joint(0).name));
  const double lf = leg_length(from), lt = leg_length(to);
  const double stride = lf > 0 && lt > 0 ? lt / lf : 1.0;
  Motion out(motion.num_frames, to.num_channels(), motion.frame_time);
  for (int f = 0; f < motion.num_frames; ++f)
    for (int c = 0; c < to.num_channels(); ++c) {
      const int sc = source[static_cast<std::size_t>(c)];
      double v = sc < 0 ? 0.0 : motion.at(f, sc);
      if (to.channel_joint(c) == 0 && is_translation(to.channel_dof(c))) v *= stride;
      const ChannelLimit& l = to.channel_limit(c);
      out.at(f, c) = std::clamp(v, l.lo, l.hi);
    }
  return out;
}

MarkerTake make_template_take(const Subject& subject, const Motion& motion, double noise_sigma, std::uint64_t seed) {
  if (!(noise_sigma >= 0) || !std::isfinite(noise_sigma))
    throw Error(fmt::format("template take: the noise must be >= 0 metres, got {}", noise_sigma));
  MarkerTake take = skin_markers(subject, motion);
  take.source_units = "mm";
  if (noise_sigma > 0) {
    // Uniform on [-sqrt(3) sigma, sqrt(3) sigma] from a 64-bit LCG: the same numbers on every platform.
    std::uint64_t s = seed * 0x9E3779B97F4A7C15ULL + 1;
    for (auto& p : take.positions())
      for (int k = 0; k < 3; ++k) {
        s = s * 6364136223846793005ULL + 1442695040888963407ULL;
        p[k] += noise_sigma * ((static_cast<double>(s >> 11) / 9007199254740992.0) * 2.0 - 1.0) * 1.7320508;
      }
  }
  return take;
}

}  // namespace kinrepair::synth
