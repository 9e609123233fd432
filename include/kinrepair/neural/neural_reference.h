// The neural kinematic reference (Holden 2018's robust solver, algorithms.md §4) behind the repair's
// KinematicReference interface (repair/reference.h).
//
// Per take: outlier removal with the distance ranges of the ordinary solve (as RobustSolveReference),
// the frame F of the valid torso markers (frames with fewer than 3 take F from the nearest frame that
// has them), the network (model.h) on every frame, rotations re-orthogonalised (nearest rotation),
// mapped back by F and the subject's lab transform into skeleton space and units, then the
// Savitzky-Golay filter (smooth_trajectory).
//
// Works for any subject whose layout has every model marker label and whose skeleton has every model
// joint by name; the network's offsets Z^ are taken from the subject's own layout (each marker's
// rest-pose position relative to the model's attachment joints), so a subject calibrated elsewhere with
// other attachment joints works too. Skeleton joints the model lacks follow their parent at rest.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "kinrepair/neural/model.h"
#include "kinrepair/repair/reference.h"

namespace kinrepair {

struct NeuralReferenceOptions {
  OutlierOptions outliers;
  int smoothing_window = 7;  // Savitzky-Golay frames (odd; <= 1: none)
  int min_torso_markers = 3;
};

class NeuralReference : public KinematicReference {
 public:
  // Shares the model (cheap to copy the reference).
  explicit NeuralReference(std::shared_ptr<const NeuralModel> model, NeuralReferenceOptions options = {});
  // The shipped model of a marker set (load_default_model).
  static NeuralReference with_default_model(const std::string& marker_set = "cmu41",
                                            NeuralReferenceOptions options = {});

  std::string name() const override { return "neural"; }
  // Its smoothing window; the root is taken as guessed with fewer than 2 of its markers in view.
  ReferenceTraits traits() const override {
    ReferenceTraits t;
    t.smoothing_window = options_.smoothing_window;
    return t;
  }
  // Throws kinrepair::Error when the subject lacks a model marker label or joint, or no frame has
  // enough valid torso markers. The result has no channels (the network gives transforms only), so
  // the repair neither refines nor refills from it (can_resolve() is false).
  ReferenceSolve solve(const Subject& subject, const MarkerTake& take, const MarkerMatch& match,
                       const Motion* ordinary, const RunContext& run) const override;

  // The network alone on markers in layout order (frame-major, subject.layout.num_markers() per frame,
  // lab metres, with validity): no outlier removal, no filter. Exposed for tests and the evaluation.
  // `compact`: held as quaternions (JointTrajectory), for a trajectory that is smoothed next.
  JointTrajectory solve_markers(const Subject& subject, const std::vector<Eigen::Vector3d>& observed,
                                const std::vector<std::uint8_t>& valid, int num_frames, int num_threads,
                                bool compact = false) const;

  const NeuralModel& model() const { return *model_; }

 private:
  std::shared_ptr<const NeuralModel> model_;
  NeuralReferenceOptions options_;
};

}  // namespace kinrepair
