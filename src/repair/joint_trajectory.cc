#include "kinrepair/repair/joint_trajectory.h"

#include <fmt/format.h>

#include "kinrepair/core/error.h"

namespace kinrepair {

JointTrajectory::JointTrajectory(int num_frames, int num_joints, bool compact)
    : frames_(num_frames), joints_(num_joints), compact_form_(compact) {
  if (num_frames < 0 || num_joints < 0)
    throw Error(fmt::format("JointTrajectory: {} frames x {} joints", num_frames, num_joints));
  const std::size_t n = static_cast<std::size_t>(num_frames) * num_joints;
  if (compact) {
    packed_.assign(n, Packed{{0.0, 0.0, 0.0, 1.0}, {0.0, 0.0, 0.0}});
    frame_has_whole_.assign(static_cast<std::size_t>(num_frames), 0);
  } else {
    whole_.assign(n, RigidTransform::identity());
  }
}

Eigen::Quaterniond JointTrajectory::rotation_quaternion(int f, int j) const {
  const std::size_t i = index(f, j);
  if (!compact_form_) return Eigen::Quaterniond(whole_[i].rotation);
  if (frame_has_whole_[static_cast<std::size_t>(f)]) {
    const auto it = whole_entries_.find(i);
    if (it != whole_entries_.end()) return Eigen::Quaterniond(it->second.rotation);
  }
  const Packed& p = packed_[i];
  return Eigen::Quaterniond(p.q[3], p.q[0], p.q[1], p.q[2]);
}

Eigen::Vector3d JointTrajectory::translation(int f, int j) const {
  const std::size_t i = index(f, j);
  if (!compact_form_) return whole_[i].translation;
  if (!packed_at(f, i)) return whole_entries_.find(i)->second.translation;
  const Packed& p = packed_[i];
  return Eigen::Vector3d(p.t[0], p.t[1], p.t[2]);
}

void JointTrajectory::set(int f, int j, const RigidTransform& g) {
  const std::size_t i = index(f, j);
  if (!compact_form_) {
    whole_[i] = g;
    return;
  }
  whole_entries_[i] = g;
  frame_has_whole_[static_cast<std::size_t>(f)] = 1;
}

void JointTrajectory::set(int f, int j, const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation) {
  const std::size_t i = index(f, j);
  if (!compact_form_) {
    whole_[i].rotation = rotation.toRotationMatrix();
    whole_[i].translation = translation;
    return;
  }
  if (frame_has_whole_[static_cast<std::size_t>(f)]) whole_entries_.erase(i);
  Packed& p = packed_[i];
  for (int a = 0; a < 4; ++a) p.q[a] = rotation.coeffs()[a];
  for (int a = 0; a < 3; ++a) p.t[a] = translation[a];
}

void JointTrajectory::copy_from(int f, int j, const JointTrajectory& other, int of) {
  if (other.compact_form_ && other.packed_at(of, other.index(of, j))) {
    set(f, j, other.rotation_quaternion(of, j), other.translation(of, j));
  } else {
    set(f, j, other.at(of, j));
  }
}

RigidTransform* JointTrajectory::whole_frame(int f) {
  if (compact_form_) throw Error("JointTrajectory::whole_frame: the trajectory is held compact");
  return whole_.data() + static_cast<std::size_t>(f) * joints_;
}

const RigidTransform* JointTrajectory::whole_frame(int f) const {
  if (compact_form_) throw Error("JointTrajectory::whole_frame: the trajectory is held compact");
  return whole_.data() + static_cast<std::size_t>(f) * joints_;
}

std::size_t JointTrajectory::bytes() const {
  return whole_.capacity() * sizeof(RigidTransform) + packed_.capacity() * sizeof(Packed) + frame_has_whole_.capacity() +
         whole_entries_.size() * (sizeof(RigidTransform) + 2 * sizeof(std::size_t));
}

}  // namespace kinrepair
