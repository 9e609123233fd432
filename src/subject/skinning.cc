#include "kinrepair/subject/skinning.h"

#include <fmt/format.h>

#include "kinrepair/core/error.h"
#include "kinrepair/skeleton/forward_kinematics.h"

namespace kinrepair {

void skin_markers_skeleton(const Subject& subject, const RigidTransform* globals, Eigen::Vector3d* out) {
  const auto& markers = subject.layout.markers;
  for (std::size_t m = 0; m < markers.size(); ++m)
    out[m] = skin_marker_skeleton(markers[m], [globals](int j) -> const RigidTransform& { return globals[j]; });
}

void skin_markers(const Subject& subject, const RigidTransform* globals, Eigen::Vector3d* out_positions_lab) {
  skin_markers_skeleton(subject, globals, out_positions_lab);
  const int n = subject.layout.num_markers();
  for (int m = 0; m < n; ++m) out_positions_lab[m] = subject.lab.to_lab(out_positions_lab[m]);
}

MarkerTake skin_markers(const Subject& subject, const Motion& motion) {
  if (motion.num_channels != subject.skeleton.num_channels() || motion.num_frames < 0 ||
      motion.values.size() != static_cast<std::size_t>(motion.num_frames) * motion.num_channels)
    throw Error(fmt::format("skinning: motion has {} frames x {} channels, skeleton has {} channels",
                            motion.num_frames, motion.num_channels, subject.skeleton.num_channels()));
  const int nm = subject.layout.num_markers();
  MarkerTake take(motion.num_frames, nm);
  for (int m = 0; m < nm; ++m) take.labels[static_cast<std::size_t>(m)] = subject.layout.markers[static_cast<std::size_t>(m)].label;
  take.rate = motion.rate();
  std::vector<RigidTransform> globals(static_cast<std::size_t>(subject.skeleton.num_joints()));
  for (int f = 0; f < motion.num_frames; ++f) {
    forward_kinematics(subject.skeleton, motion.frame(f), globals.data());
    if (nm == 0) continue;
    skin_markers(subject, globals.data(), &take.position(f, 0));
    for (int m = 0; m < nm; ++m) take.set_valid(f, m, true);
  }
  return take;
}

}  // namespace kinrepair
