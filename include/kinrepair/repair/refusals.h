// What `kinrepair repair` refuses to do, with its messages, for the CLI and the Python module alike:
// each throws kinrepair::Error naming the take (`path`) and how to go on anyway.
#pragma once
#include <string>
#include <vector>

#include "kinrepair/core/error.h"
#include "kinrepair/core/marker_take.h"
#include "kinrepair/repair/invented.h"
#include "kinrepair/repair/subject_fit.h"

namespace kinrepair {

// A truncated take (a warning of kind kTruncated among the read's): a repaired file of it would
// silently be shorter than the session it came from (--allow-truncated repairs it anyway).
void refuse_truncated_take(const std::vector<Warning>& warnings, const std::string& path);

// A subject file (`subject_path`) whose fit to the take says it is another body's (--force-subject).
void refuse_misfit_subject(const SubjectFit& fit, const std::string& path, const std::string& subject_path);

// More than `max_invented` (0-1) of a marker's track invented (--max-invented; below 0: no limit).
void refuse_invented(const InventedSummary& invented, const MarkerTake& take, double max_invented,
                     const std::string& path);

}  // namespace kinrepair
