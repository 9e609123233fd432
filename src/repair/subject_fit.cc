#include "kinrepair/repair/subject_fit.h"

#include <algorithm>

#include <fmt/format.h>

namespace kinrepair {

std::string SubjectFit::describe() const {
  return fmt::format("the subject's solve of the take leaves a quarter of the markers {:.1f} mm or more from it "
                     "(median frame), {} the {:.1f} mm {}",
                     1e3 * marker_distance_q25_m, fits ? "within" : "beyond", 1e3 * bound_m,
                     from_calibration ? "its calibration allows" : "allowed for a subject without a recorded calibration");
}

SubjectFit check_subject_fit(const Subject& subject, const SolveSummary& solve, const SubjectFitOptions& options) {
  SubjectFit fit;
  fit.marker_distance_q25_m = solve.marker_distance_q25;
  fit.from_calibration = subject.calibration_rms_m > 0.0;
  fit.bound_m = fit.from_calibration ? std::max(options.factor * subject.calibration_rms_m,
                                                subject.calibration_rms_m + options.margin_m)
                                     : options.absolute_m;
  fit.fits = !(solve.marker_distance_q25 > fit.bound_m);  // NaN does not fit
  return fit;
}

}  // namespace kinrepair
