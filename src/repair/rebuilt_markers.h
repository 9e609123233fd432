// X̂ = LBS(Ŷ, Z), the markers rebuilt from the reference (private to the library).
#pragma once

#include <Eigen/Core>

#include "kinrepair/repair/joint_trajectory.h"
#include "kinrepair/subject/skinning.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

// Marker k at frame f skinned from the reference's transforms where it is read, not held: a frame x
// marker grid of X̂ is 24 B a sample, as large as the take, and the stages read it a few times per
// sample at most (skinning one marker is a few joint transforms). skin_marker_skeleton and the lab
// transform are the arithmetic of skin_markers, so the values are those of a whole rebuilt take, bit for
// bit. Reads the trajectory it was given as it is at the time (a solve of the reference again changes X̂).
class RebuiltMarkers {
 public:
  RebuiltMarkers() = default;
  RebuiltMarkers(const Subject& subject, const JointTrajectory& reference) : subject_(&subject), reference_(&reference) {}

  bool empty() const { return reference_ == nullptr || reference_->empty(); }
  Eigen::Vector3d operator()(int f, int k) const {
    const LayoutMarker& marker = subject_->layout.markers[static_cast<std::size_t>(k)];
    return subject_->lab.to_lab(skin_marker_skeleton(marker, [&](int j) { return reference_->at(f, j); }));
  }

 private:
  const Subject* subject_ = nullptr;
  const JointTrajectory* reference_ = nullptr;
};

}  // namespace kinrepair
