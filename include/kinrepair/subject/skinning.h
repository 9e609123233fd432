// Linear blend skinning of a subject's markers (see marker_layout.h and subject.h).
#pragma once

#include "kinrepair/core/marker_take.h"
#include "kinrepair/skeleton/skeleton.h"
#include "kinrepair/skeleton/transform.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

// Marker positions of one frame in the lab (metres) from the global joint transforms of that frame
// (forward_kinematics; num_joints() entries, skeleton units). out_positions_lab must hold
// layout.num_markers() entries. No allocation, no checks (the subject is assumed validated).
void skin_markers(const Subject& subject, const RigidTransform* globals, Eigen::Vector3d* out_positions_lab);

// Same, in skeleton space (skeleton units, before the lab transform).
void skin_markers_skeleton(const Subject& subject, const RigidTransform* globals, Eigen::Vector3d* out);

// One marker in skeleton space from the transforms `joint(j)` gives for its attachments' joints: the
// arithmetic skin_markers_skeleton does for each marker (so the same bits), for callers that skin a
// marker where they read it rather than a whole frame.
template <class JointTransform>
Eigen::Vector3d skin_marker_skeleton(const LayoutMarker& marker, JointTransform&& joint) {
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  for (const MarkerAttachment& a : marker.attachments) x += a.weight * joint(a.joint).apply(a.offset);
  return x;
}

// Markers of a whole motion as a take: labels from the layout, every sample valid, rate from the
// motion's frame time. Throws kinrepair::Error when the motion does not fit the skeleton.
MarkerTake skin_markers(const Subject& subject, const Motion& motion);

}  // namespace kinrepair
