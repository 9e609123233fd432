#include "kinrepair/repair/refusals.h"

#include <fmt/format.h>

namespace kinrepair {

void refuse_truncated_take(const std::vector<Warning>& warnings, const std::string& path) {
  for (const auto& w : warnings)
    if (w.kind == WarningKind::kTruncated)
      throw Error(fmt::format("{}: {}{}{} (repair refuses a truncated take; --allow-truncated repairs the frames "
                              "that are there)",
                              path, w.where.to_string(), w.where.to_string().empty() ? "" : ": ", w.message));
}

void refuse_misfit_subject(const SubjectFit& fit, const std::string& path, const std::string& subject_path) {
  if (fit.fits) return;
  throw Error(fmt::format("{}: {}: {} (the subject does not fit this take: another person's, or other markers? "
                          "--force-subject repairs with it anyway)",
                          path, subject_path, fit.describe()));
}

void refuse_invented(const InventedSummary& invented, const MarkerTake& take, double max_invented,
                     const std::string& path) {
  if (max_invented < 0.0 || invented.max_fraction <= max_invented) return;
  throw Error(fmt::format("{}: {:.1f} % of marker {}'s track would be invented (no observation near it), above "
                          "--max-invented {} ({} markers with invented samples); nothing written",
                          path, 100.0 * invented.max_fraction, take.labels[invented.worst_column], max_invented,
                          invented.markers.size()));
}

}  // namespace kinrepair
