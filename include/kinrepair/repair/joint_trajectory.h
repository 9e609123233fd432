// Global joint transforms per frame: a reference's Ŷ (skeleton space, skeleton units).
#pragma once

#include <cstddef>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "kinrepair/skeleton/transform.h"

namespace kinrepair {

// num_frames x num_joints global transforms, frame-major, held in one of two forms:
// - whole: a RigidTransform (96 bytes) per frame and joint;
// - compact: a unit quaternion and a translation (56 bytes). The references' smoother writes every
//   rotation from a filtered quaternion, so holding that quaternion and expanding it on read
//   (Eigen's toRotationMatrix, the conversion the smoother used) gives the same bits as holding the
//   matrix. A long take's Ŷ is the repair's largest buffer; this takes 40 % off it.
// A transform set as a matrix into a compact trajectory (e.g. a span solved again that was too short
// to smooth) is kept whole beside it, so reads always give what was set.
class JointTrajectory {
 public:
  JointTrajectory() = default;
  // Identity transforms.
  JointTrajectory(int num_frames, int num_joints, bool compact = false);

  int num_frames() const { return frames_; }
  int num_joints() const { return joints_; }
  bool compact() const { return compact_form_; }
  bool empty() const { return frames_ == 0; }

  // Joint j's transform at frame f.
  RigidTransform at(int f, int j) const {
    const std::size_t i = index(f, j);
    if (!compact_form_) return whole_[i];
    if (frame_has_whole_[static_cast<std::size_t>(f)]) {
      const auto it = whole_entries_.find(i);
      if (it != whole_entries_.end()) return it->second;
    }
    const Packed& p = packed_[i];
    RigidTransform g;
    g.rotation = Eigen::Quaterniond(p.q[3], p.q[0], p.q[1], p.q[2]).toRotationMatrix();
    g.translation = Eigen::Vector3d(p.t[0], p.t[1], p.t[2]);
    return g;
  }
  // Every joint of frame f into out[0 .. num_joints).
  void get_frame(int f, RigidTransform* out) const {
    for (int j = 0; j < joints_; ++j) out[j] = at(f, j);
  }
  // The rotation as a quaternion (what the smoother filters): as held, or made from the matrix.
  Eigen::Quaterniond rotation_quaternion(int f, int j) const;
  Eigen::Vector3d translation(int f, int j) const;

  // Exact in both forms.
  void set(int f, int j, const RigidTransform& g);
  // The rotation from a quaternion: held as it is (compact) or expanded (whole); either reads back the same.
  void set(int f, int j, const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation);

  // Joint j at frame f becomes `other`'s at frame of, exactly (a held quaternion stays one).
  void copy_from(int f, int j, const JointTrajectory& other, int of);

  // The whole form's transforms of frame f (Error on a compact trajectory): for writers that build a
  // frame joint by joint, each from its parent.
  RigidTransform* whole_frame(int f);
  const RigidTransform* whole_frame(int f) const;

  // Bytes held (for the memory figures).
  std::size_t bytes() const;

 private:
  struct Packed {
    double q[4];  // x, y, z, w (Eigen's coefficient order)
    double t[3];
  };
  std::size_t index(int f, int j) const { return static_cast<std::size_t>(f) * joints_ + j; }
  // Compact form: the entry (f, j) is a held quaternion, not a transform set whole.
  bool packed_at(int f, std::size_t i) const {
    return !frame_has_whole_[static_cast<std::size_t>(f)] || whole_entries_.find(i) == whole_entries_.end();
  }

  int frames_ = 0, joints_ = 0;
  bool compact_form_ = false;
  std::vector<RigidTransform> whole_;                          // whole form
  std::vector<Packed> packed_;                                 // compact form
  std::vector<std::uint8_t> frame_has_whole_;                  // compact form: 1 where whole_entries_ has an entry
  std::unordered_map<std::size_t, RigidTransform> whole_entries_;  // compact form: transforms set as matrices
};

}  // namespace kinrepair
