// The skeleton model: an immutable joint hierarchy plus plain arrays of channel values.
//
// A Skeleton describes joints and their degrees of freedom; a pose is nothing but a flat array
// of doubles (one per channel, Skeleton::num_channels() long) and an animation is a Motion, a
// frame-major array of such poses. This keeps the hot paths (FK, the per-frame IK solver, its
// Jacobians) free of per-sample objects and makes a pose trivially copyable.
//
// Local transform of joint j, with its channel values v[0..n) (column vectors):
//   L_j = T(offset + sum of translation channels) * pre_rotation * X(c_0) * ... * X(c_n-1)
//         * post_rotation
// where X(c) is the elementary rotation of a rotation channel (radians, right-hand rule about the
// joint's own axes after pre_rotation) and translation channels move along the PARENT's axes
// (their place in the channel list does not matter). The global transform is
//   G_j = G_parent(j) * L_j,  G_root = L_root.
// Lengths (offsets, translation channels, end sites) are in skeleton units; metres_per_unit()
// converts them. Angles are radians everywhere inside kinrepair; files in degrees are converted
// when read and written.
//
// BVH joints have pre = post = identity. ASF bones have pre = C, post = C^-1 with C the bone's
// `axis` frame, so that the rest pose (all channels 0) has every joint frame aligned with the
// world and offsets are plain world-frame vectors (see docs/skeleton.md).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace kinrepair {

// One degree of freedom of a joint: translation or rotation along / about x, y or z.
enum class Dof : std::uint8_t { kTx, kTy, kTz, kRx, kRy, kRz };

inline bool is_rotation(Dof d) { return d >= Dof::kRx; }
inline bool is_translation(Dof d) { return d <= Dof::kTz; }
// 0, 1, 2 for x, y, z.
inline int dof_axis(Dof d) { return static_cast<int>(d) % 3; }
// "tx", "ty", "tz", "rx", "ry", "rz".
const char* dof_name(Dof d);

// Allowed range of one channel, in radians (rotation) or skeleton units (translation).
// Infinite bounds mean "no limit".
struct ChannelLimit {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool is_limited() const {
    return lo > -std::numeric_limits<double>::infinity() || hi < std::numeric_limits<double>::infinity();
  }
};

struct Joint {
  std::string name;
  // Index of the parent joint, -1 for the root. Parents always come before their children.
  int parent = -1;
  // Rest offset of this joint from its parent joint, in the parent's frame, skeleton units.
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  // Constant rotations around the channel rotations (see the file comment).
  Eigen::Matrix3d pre_rotation = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d post_rotation = Eigen::Matrix3d::Identity();
  // Channels in order of composition; their values are consecutive in a frame vector, starting
  // at first_channel.
  std::vector<Dof> channels;
  // One per channel (Skeleton fills missing ones with "no limit").
  std::vector<ChannelLimit> limits;
  // Index of this joint's first value in a frame vector (computed by Skeleton).
  int first_channel = 0;
  // Tip of a leaf bone in this joint's frame (BVH "End Site", ASF leaf bone end), if known.
  std::optional<Eigen::Vector3d> end_site;

  int num_channels() const { return static_cast<int>(channels.size()); }
};

// An immutable, validated joint hierarchy.
class Skeleton {
 public:
  Skeleton() = default;
  // Validates and freezes the joints: joint 0 must be the only root (parent -1), every other
  // parent index must point to an earlier joint, limits must be empty or one per channel (empty
  // ones become "no limit"), offsets and rotations finite. first_channel is recomputed.
  // metres_per_unit: metres per skeleton length unit, 0 when unknown.
  // Throws kinrepair::Error naming the joint when a rule is broken.
  explicit Skeleton(std::vector<Joint> joints, double metres_per_unit = 0.0);

  const std::vector<Joint>& joints() const { return joints_; }
  const Joint& joint(int j) const { return joints_[static_cast<std::size_t>(j)]; }
  int num_joints() const { return static_cast<int>(joints_.size()); }
  // Length of a frame vector.
  int num_channels() const { return num_channels_; }
  // Index of the first joint with this name, or -1.
  int find_joint(std::string_view name) const;
  // Children of joint j, in joint order.
  const std::vector<int>& children(int j) const { return children_[static_cast<std::size_t>(j)]; }

  // Metres per skeleton unit (best knowledge of the file's unit), 0 when unknown.
  double metres_per_unit() const { return metres_per_unit_; }
  // A copy with another unit factor (e.g. a BVH whose unit the caller knows).
  Skeleton with_metres_per_unit(double metres_per_unit) const;

  // Flat per-channel views for solvers: the joint, the dof and the limit of channel c.
  int channel_joint(int c) const { return channel_joint_[static_cast<std::size_t>(c)]; }
  Dof channel_dof(int c) const { return channel_dof_[static_cast<std::size_t>(c)]; }
  const ChannelLimit& channel_limit(int c) const { return channel_limit_[static_cast<std::size_t>(c)]; }

  // Number of joints with an end site.
  int num_end_sites() const { return num_end_sites_; }
  // True when joint j has pre or post rotations other than the identity (FK skips them otherwise).
  bool has_pre_rotation(int j) const { return flags_[static_cast<std::size_t>(j)] & kPre; }
  bool has_post_rotation(int j) const { return flags_[static_cast<std::size_t>(j)] & kPost; }

 private:
  static constexpr std::uint8_t kPre = 1, kPost = 2;
  std::vector<Joint> joints_;
  std::vector<std::vector<int>> children_;
  std::vector<int> channel_joint_;
  std::vector<Dof> channel_dof_;
  std::vector<ChannelLimit> channel_limit_;
  std::vector<std::uint8_t> flags_;
  int num_channels_ = 0;
  int num_end_sites_ = 0;
  double metres_per_unit_ = 0.0;
};

// An animation: num_frames poses of num_channels values each, frame-major.
// Rotation channels in radians, translation channels in skeleton units.
struct Motion {
  double frame_time = 0.0;  // seconds between frames
  int num_frames = 0;
  int num_channels = 0;
  std::vector<double> values;  // num_frames * num_channels

  Motion() = default;
  // All values zero.
  Motion(int frames, int channels, double frame_time_s)
      : frame_time(frame_time_s),
        num_frames(frames),
        num_channels(channels),
        values(static_cast<std::size_t>(frames) * static_cast<std::size_t>(channels), 0.0) {}

  double* frame(int f) { return values.data() + static_cast<std::size_t>(f) * num_channels; }
  const double* frame(int f) const { return values.data() + static_cast<std::size_t>(f) * num_channels; }
  double& at(int f, int c) { return frame(f)[c]; }
  double at(int f, int c) const { return frame(f)[c]; }
  // Frames per second (0 when frame_time is 0).
  double rate() const { return frame_time > 0.0 ? 1.0 / frame_time : 0.0; }
};

}  // namespace kinrepair
