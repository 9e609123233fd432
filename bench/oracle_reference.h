// The best reference the body model allows, for the repair's measurements (repair_constants_bench,
// gap_diagnosis): the ordinary solve of the clean take, whatever is corrupted. It rejects outliers as
// the robust reference does (detection marks them), so only the poses differ from the default.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "kinrepair/repair/reference.h"

namespace kinrepair {

class OracleReference : public KinematicReference {
 public:
  explicit OracleReference(JointTrajectory clean) : clean_(std::move(clean)) {}
  std::string name() const override { return "oracle"; }
  ReferenceSolve solve(const Subject& subject, const MarkerTake& take, const MarkerMatch& match,
                       const Motion* ordinary, const RunContext& run) const override {
    std::vector<std::uint8_t> rejected;
    remove_take_outliers(subject, take, match, ordinary, RobustSolveOptions{}.outliers, run.num_threads, &rejected,
                         "oracle reference");
    ReferenceSolve out;
    out.globals = clean_;
    out.rejected = FrameGrid<std::uint8_t>(take.num_frames(), subject.layout.num_markers(), std::move(rejected));
    return out;
  }

 private:
  JointTrajectory clean_;
};

}  // namespace kinrepair
