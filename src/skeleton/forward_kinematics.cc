#include "kinrepair/skeleton/forward_kinematics.h"

#include <fmt/format.h>

#include "kinrepair/core/error.h"
#include "kinrepair/skeleton/euler.h"

namespace kinrepair {
namespace {

// Local transform of joint j into r (rotation) and t (translation); the FK inner loop.
inline void local_parts(const Skeleton& s, int j, const double* frame, Eigen::Matrix3d& r,
                        Eigen::Vector3d& t) {
  const Joint& joint = s.joint(j);
  t = joint.offset;
  if (s.has_pre_rotation(j)) {
    r = joint.pre_rotation;
  } else {
    r.setIdentity();
  }
  const double* v = frame + joint.first_channel;
  const std::size_t n = joint.channels.size();
  for (std::size_t c = 0; c < n; ++c) {
    const Dof d = joint.channels[c];
    if (is_rotation(d)) {
      right_multiply_axis_rotation(r, static_cast<Axis>(dof_axis(d)), v[c]);
    } else {
      t[dof_axis(d)] += v[c];
    }
  }
  if (s.has_post_rotation(j)) r = r * joint.post_rotation;
}

void check_motion(const Skeleton& s, const Motion& m) {
  if (m.num_channels != s.num_channels() || m.num_frames < 0 ||
      m.values.size() != static_cast<std::size_t>(m.num_frames) * static_cast<std::size_t>(m.num_channels))
    throw Error(
        fmt::format("forward kinematics: motion has {} frames x {} channels ({} values), skeleton has {} "
                    "channels",
                    m.num_frames, m.num_channels, m.values.size(), s.num_channels()));
}

}  // namespace

RigidTransform local_transform(const Skeleton& skeleton, int j, const double* frame_values) {
  RigidTransform l;
  local_parts(skeleton, j, frame_values, l.rotation, l.translation);
  return l;
}

void forward_kinematics(const Skeleton& skeleton, const double* frame_values, RigidTransform* out_globals) {
  const int n = skeleton.num_joints();
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  for (int j = 0; j < n; ++j) {
    local_parts(skeleton, j, frame_values, r, t);
    const int p = skeleton.joint(j).parent;
    RigidTransform& g = out_globals[j];
    if (p < 0) {
      g.rotation = r;
      g.translation = t;
    } else {
      const RigidTransform& gp = out_globals[p];
      g.translation.noalias() = gp.rotation * t;
      g.translation += gp.translation;
      g.rotation.noalias() = gp.rotation * r;
    }
  }
}

std::vector<RigidTransform> forward_kinematics(const Skeleton& skeleton, const Motion& motion) {
  check_motion(skeleton, motion);
  const std::size_t nj = static_cast<std::size_t>(skeleton.num_joints());
  std::vector<RigidTransform> out(static_cast<std::size_t>(motion.num_frames) * nj);
  for (int f = 0; f < motion.num_frames; ++f)
    forward_kinematics(skeleton, motion.frame(f), out.data() + static_cast<std::size_t>(f) * nj);
  return out;
}

void joint_positions(const Skeleton& skeleton, const double* frame_values, RigidTransform* scratch,
                     Eigen::Vector3d* out) {
  forward_kinematics(skeleton, frame_values, scratch);
  for (int j = 0; j < skeleton.num_joints(); ++j) out[j] = scratch[j].translation;
}

std::vector<Eigen::Vector3d> joint_positions(const Skeleton& skeleton, const Motion& motion) {
  check_motion(skeleton, motion);
  const std::size_t nj = static_cast<std::size_t>(skeleton.num_joints());
  std::vector<RigidTransform> scratch(nj);
  std::vector<Eigen::Vector3d> out(static_cast<std::size_t>(motion.num_frames) * nj);
  for (int f = 0; f < motion.num_frames; ++f)
    joint_positions(skeleton, motion.frame(f), scratch.data(), out.data() + static_cast<std::size_t>(f) * nj);
  return out;
}

void end_site_positions(const Skeleton& skeleton, const RigidTransform* globals, Eigen::Vector3d* out) {
  int e = 0;
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const auto& site = skeleton.joint(j).end_site;
    if (site) out[e++] = globals[j].apply(*site);
  }
}

}  // namespace kinrepair
