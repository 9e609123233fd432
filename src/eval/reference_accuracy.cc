// Joint accuracy of kinematic references on held-out motions (eval/reference_accuracy.h).
#include "kinrepair/eval/reference_accuracy.h"
#include "eval/reference_accuracy_internal.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "corrupt/random.h"
#include "kinrepair/core/error.h"
#include "kinrepair/io/asf_amc.h"
#include "kinrepair/subject/skinning.h"

namespace kinrepair {

Subject subject_on_skeleton(const Subject& template_subject, const Skeleton& skeleton, std::string name) {
  const double mpu = skeleton.metres_per_unit();
  if (!(mpu > 0.0) || !std::isfinite(mpu)) throw Error("subject_on_skeleton: the skeleton has no length unit");
  Subject s;
  s.name = std::move(name);
  s.skeleton = skeleton;
  s.lab.scale = mpu;
  s.lab.rotation = y_up_to_z_up();
  s.lab.translation.setZero();
  const double to_units = template_subject.lab.scale / mpu;
  for (const LayoutMarker& tm : template_subject.layout.markers) {
    LayoutMarker m;
    m.label = tm.label;
    for (const MarkerAttachment& ta : tm.attachments) {
      const std::string& joint = template_subject.skeleton.joint(ta.joint).name;
      const int j = skeleton.find_joint(joint);
      if (j < 0) throw Error(fmt::format("subject_on_skeleton: the skeleton has no joint '{}' (marker {})", joint, tm.label));
      m.attachments.push_back({j, ta.weight, ta.offset * to_units});
    }
    s.layout.markers.push_back(std::move(m));
  }
  s.validate();
  return s;
}

std::vector<NeuralMotionFile> spread_files(const std::vector<NeuralMotionFile>& files, int count) {
  const auto n = static_cast<long long>(files.size());
  if (count <= 0) return {};
  if (count >= n) return files;
  std::vector<NeuralMotionFile> out;
  for (long long i = 0; i < count; ++i) out.push_back(files[static_cast<std::size_t>((2 * i + 1) * n / (2 * count))]);
  return out;
}

std::vector<NeuralMotionFile> hdm05_files(const std::vector<NeuralMotionFile>& files) {
  std::vector<NeuralMotionFile> out;
  for (const NeuralMotionFile& f : files)
    if (f.asf.filename().string().rfind("HDM_", 0) == 0 && f.asf.parent_path().filename() == "asf" &&
        f.asf.parent_path().parent_path().filename() == "hdm05")
      out.push_back(f);
  return out;
}

std::uint64_t name_seed(std::string_view name) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (const char c : name) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ULL;
  }
  return h;
}

void add_marker_noise(MarkerTake& take, double sigma_m, std::uint64_t seed) {
  if (!(sigma_m > 0.0)) return;
  corrupt_detail::Random rng(seed);
  for (int f = 0; f < take.num_frames(); ++f)
    for (int k = 0; k < take.num_markers(); ++k)
      if (take.valid(f, k)) take.position(f, k) += rng.normal3(sigma_m);
}

namespace {

// Wraps rotation values outside their limits by 2 pi where that is enough; counts what is still outside.
LimitChanges wrap_into_limits(const Skeleton& skeleton, Motion& motion) {
  if (motion.num_channels != skeleton.num_channels()) throw Error("limits: the motion does not fit the skeleton");
  LimitChanges ch;
  ch.values = static_cast<long long>(motion.num_frames) * motion.num_channels;
  for (int f = 0; f < motion.num_frames; ++f)
    for (int c = 0; c < motion.num_channels; ++c) {
      double& v = motion.at(f, c);
      const ChannelLimit& l = skeleton.channel_limit(c);
      if (v >= l.lo && v <= l.hi) continue;
      if (is_rotation(skeleton.channel_dof(c))) {
        const double w = v < l.lo ? v + 2.0 * M_PI : v - 2.0 * M_PI;
        if (w >= l.lo && w <= l.hi) {
          v = w;
          ++ch.wrapped;
          continue;
        }
      }
      if (std::max(l.lo - v, v - l.hi) > 1e-9) ++ch.outside;
    }
  return ch;
}

}  // namespace

LimitChanges limit_motion(const Skeleton& skeleton, Motion& motion) {
  const LimitChanges ch = wrap_into_limits(skeleton, motion);
  for (int f = 0; f < motion.num_frames; ++f)
    for (int c = 0; c < motion.num_channels; ++c)
      motion.at(f, c) = std::clamp(motion.at(f, c), skeleton.channel_limit(c).lo, skeleton.channel_limit(c).hi);
  return ch;
}

Skeleton widen_limits(const Skeleton& skeleton, Motion& motion, LimitChanges* changes) {
  const LimitChanges ch = wrap_into_limits(skeleton, motion);
  if (changes != nullptr) *changes = ch;
  std::vector<Joint> joints = skeleton.joints();
  for (int c = 0; c < skeleton.num_channels(); ++c) {
    Joint& j = joints[static_cast<std::size_t>(skeleton.channel_joint(c))];
    const auto k = static_cast<std::size_t>(c - j.first_channel);
    if (j.limits.size() != j.channels.size()) j.limits.resize(j.channels.size());
    ChannelLimit& l = j.limits[k];
    for (int f = 0; f < motion.num_frames; ++f) {
      l.lo = std::min(l.lo, motion.at(f, c));
      l.hi = std::max(l.hi, motion.at(f, c));
    }
  }
  return Skeleton(std::move(joints), skeleton.metres_per_unit());
}

HeldOutClip load_held_out_clip(const NeuralMotionFile& file, const Subject& template_subject, int max_frames,
                               double noise_m, TruthLimits limits) {
  HeldOutClip clip;
  clip.name = file.amc.stem().string();
  clip.seed = name_seed(clip.name);
  const AsfSkeleton asf = read_asf(file.asf);
  AmcFile amc = read_amc(file.amc, asf);
  Motion& m = amc.motion;
  if (max_frames > 0 && m.num_frames > max_frames) {
    m.num_frames = max_frames;
    m.values.resize(static_cast<std::size_t>(max_frames) * static_cast<std::size_t>(m.num_channels));
  }
  if (m.num_frames < 1) throw Error(fmt::format("{}: no frames", file.amc.string()));
  if (limits == TruthLimits::kClamp) {
    clip.limit_changes = limit_motion(asf.skeleton, m);
    clip.subject = subject_on_skeleton(template_subject, asf.skeleton, clip.name);
  } else {
    clip.subject = subject_on_skeleton(template_subject, widen_limits(asf.skeleton, m, &clip.limit_changes), clip.name);
  }
  clip.motion = std::move(m);
  clip.truth = joint_trajectory(clip.subject.skeleton, clip.motion);
  clip.clean = skin_markers(clip.subject, clip.motion);
  add_marker_noise(clip.clean, noise_m, clip.seed ^ 1ULL);
  return clip;
}

std::vector<int> rotation_joints(const Skeleton& skeleton) {
  std::vector<int> out;
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const auto& ch = skeleton.joint(j).channels;
    if (std::any_of(ch.begin(), ch.end(), [](Dof d) { return is_rotation(d); })) out.push_back(j);
  }
  return out;
}

BodyPart joint_body_part(std::string_view name) {
  auto has = [&](std::string_view s) { return name.find(s) != std::string_view::npos; };
  if (has("hipjoint") || has("femur") || has("tibia") || has("foot") || has("toes")) return BodyPart::kLegs;
  if (has("clavicle") || has("humerus") || has("radius") || has("wrist") || has("hand") || has("fingers") ||
      has("thumb"))
    return BodyPart::kArms;
  return BodyPart::kTorso;
}

std::string_view body_part_name(BodyPart part) {
  switch (part) {
    case BodyPart::kTorso: return "torso";
    case BodyPart::kLegs: return "legs";
    case BodyPart::kArms: return "arms";
  }
  return "?";
}

void JointErrors::add(const JointErrors& o) {
  all.add(o.all);
  for (int p = 0; p < kNumBodyParts; ++p) parts[static_cast<std::size_t>(p)].add(o.parts[static_cast<std::size_t>(p)]);
  frames += o.frames;
}

double rotation_angle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const Eigen::Matrix3d m = a.transpose() * b;
  const Eigen::Vector3d v(m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1));
  return std::atan2(0.5 * v.norm(), 0.5 * (m.trace() - 1.0));
}

JointErrors score_joints(const Subject& subject, const JointTrajectory& truth, const JointTrajectory& estimate,
                         const std::vector<int>& joints) {
  if (truth.num_frames() != estimate.num_frames() || truth.num_joints() != estimate.num_joints() ||
      truth.num_joints() != subject.skeleton.num_joints())
    throw Error(fmt::format("score_joints: truth {} x {}, estimate {} x {}, skeleton {} joints", truth.num_frames(),
                            truth.num_joints(), estimate.num_frames(), estimate.num_joints(), subject.skeleton.num_joints()));
  std::vector<int> part(joints.size());
  for (std::size_t i = 0; i < joints.size(); ++i) {
    if (joints[i] < 0 || joints[i] >= truth.num_joints()) throw Error("score_joints: joint index out of range");
    part[i] = static_cast<int>(joint_body_part(subject.skeleton.joint(joints[i]).name));
  }
  JointErrors e;
  e.frames = truth.num_frames();
  const double scale = subject.lab.scale;
  std::vector<RigidTransform> t(static_cast<std::size_t>(truth.num_joints()));
  std::vector<RigidTransform> x(t.size());
  for (int f = 0; f < truth.num_frames(); ++f) {
    truth.get_frame(f, t.data());
    estimate.get_frame(f, x.data());
    for (std::size_t i = 0; i < joints.size(); ++i) {
      const int j = joints[i];
      JointErrorSums one;
      one.position_m = scale * (x[j].translation - t[j].translation).norm();
      one.rotation_rad = rotation_angle(t[j].rotation, x[j].rotation);
      one.count = 1;
      e.all.add(one);
      e.parts[static_cast<std::size_t>(part[i])].add(one);
    }
  }
  return e;
}

}  // namespace kinrepair
