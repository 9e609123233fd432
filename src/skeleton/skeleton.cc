#include "kinrepair/skeleton/skeleton.h"

#include <fmt/format.h>

#include <cmath>

#include "kinrepair/core/error.h"

namespace kinrepair {

const char* dof_name(Dof d) {
  static const char* const kNames[] = {"tx", "ty", "tz", "rx", "ry", "rz"};
  const int i = static_cast<int>(d);
  return i >= 0 && i < 6 ? kNames[i] : "?";
}

Skeleton::Skeleton(std::vector<Joint> joints, double metres_per_unit)
    : joints_(std::move(joints)), metres_per_unit_(metres_per_unit) {
  if (!std::isfinite(metres_per_unit) || metres_per_unit < 0.0)
    throw Error(fmt::format("skeleton: metres per unit must be finite and >= 0, got {}", metres_per_unit));
  const int n = num_joints();
  children_.assign(static_cast<std::size_t>(n), {});
  flags_.assign(static_cast<std::size_t>(n), 0);
  const Eigen::Matrix3d identity = Eigen::Matrix3d::Identity();
  for (int j = 0; j < n; ++j) {
    Joint& joint = joints_[static_cast<std::size_t>(j)];
    const std::string who = fmt::format("skeleton: joint {} '{}'", j, joint.name);
    // Topology: one root, parents first.
    if (j == 0 && joint.parent != -1) throw Error(who + ": the first joint must be the root (parent -1)");
    if (j > 0 && (joint.parent < 0 || joint.parent >= j))
      throw Error(fmt::format("{}: parent {} must be an earlier joint", who, joint.parent));
    if (j > 0) children_[static_cast<std::size_t>(joint.parent)].push_back(j);
    // Geometry.
    if (!joint.offset.allFinite() || !joint.pre_rotation.allFinite() || !joint.post_rotation.allFinite() ||
        (joint.end_site && !joint.end_site->allFinite()))
      throw Error(who + ": offset, rotations and end site must be finite");
    if (joint.pre_rotation != identity) flags_[static_cast<std::size_t>(j)] |= kPre;
    if (joint.post_rotation != identity) flags_[static_cast<std::size_t>(j)] |= kPost;
    if (joint.end_site) ++num_end_sites_;
    // Channels and limits.
    if (joint.limits.empty()) joint.limits.resize(joint.channels.size());
    if (joint.limits.size() != joint.channels.size())
      throw Error(
          fmt::format("{}: {} limits for {} channels", who, joint.limits.size(), joint.channels.size()));
    for (const ChannelLimit& l : joint.limits)
      if (std::isnan(l.lo) || std::isnan(l.hi) || l.lo > l.hi)
        throw Error(fmt::format("{}: invalid limit ({}, {})", who, l.lo, l.hi));
    joint.first_channel = num_channels_;
    for (std::size_t c = 0; c < joint.channels.size(); ++c) {
      if (static_cast<int>(joint.channels[c]) > static_cast<int>(Dof::kRz))
        throw Error(who + ": invalid dof");
      channel_joint_.push_back(j);
      channel_dof_.push_back(joint.channels[c]);
      channel_limit_.push_back(joint.limits[c]);
    }
    num_channels_ += joint.num_channels();
  }
}

int Skeleton::find_joint(std::string_view name) const {
  for (int j = 0; j < num_joints(); ++j)
    if (joints_[static_cast<std::size_t>(j)].name == name) return j;
  return -1;
}

Skeleton Skeleton::with_metres_per_unit(double metres_per_unit) const {
  Skeleton copy = *this;
  if (!std::isfinite(metres_per_unit) || metres_per_unit < 0.0)
    throw Error(fmt::format("skeleton: metres per unit must be finite and >= 0, got {}", metres_per_unit));
  copy.metres_per_unit_ = metres_per_unit;
  return copy;
}

}  // namespace kinrepair
