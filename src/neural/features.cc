// Torso frame (the rigid fit of core/rigid_fit.h) and the 12-float transform blocks (neural/features.h).
#include "kinrepair/neural/features.h"

#include "kinrepair/core/rigid_fit.h"

namespace kinrepair {

bool fit_rigid_frame(const Eigen::Vector3d* layout, const Eigen::Vector3d* observed, const std::uint8_t* valid,
                     int count, RigidTransform& frame) {
  const RigidFit fit = fit_rigid(count, layout, observed, [valid](int k) { return valid[k] ? 1.0 : 0.0; });
  if (fit.count < 3) return false;
  const Eigen::Vector3d& s = fit.singular_values;
  // Collinear (or coincident) points leave the rotation about their line undetermined.
  if (!(fit.spread > 1e-12) || !(s(1) > 1e-6 * s(0)) || !(s(0) > 0.0)) return false;
  frame.rotation = fit.rotation;
  frame.translation = fit.translation;
  return true;
}

void transform_to_floats(const RigidTransform& t, float* out12) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out12[3 * r + c] = static_cast<float>(t.rotation(r, c));
  for (int i = 0; i < 3; ++i) out12[9 + i] = static_cast<float>(t.translation(i));
}

RigidTransform floats_to_transform(const float* in12) {
  RigidTransform t;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) t.rotation(r, c) = in12[3 * r + c];
  for (int i = 0; i < 3; ++i) t.translation(i) = in12[9 + i];
  return t;
}

}  // namespace kinrepair
