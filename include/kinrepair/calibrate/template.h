// Built-in subject templates (templates/*.json, see templates/README.md) as Subjects.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "kinrepair/core/marker_take.h"
#include "kinrepair/subject/subject.h"

namespace kinrepair {

// The built-in template `name` (e.g. "cmu41": the CMU 41-marker set on the CMU 31-joint skeleton,
// labels without subject prefix). Throws kinrepair::Error "unknown template 'x' (available: ...)"
// listing the built-in names, and FileError when the embedded JSON is not a valid subject.
Subject load_template(std::string_view name);

// How much of a built-in template a take's labels hold.
struct TemplateFit {
  std::string name;  // the built-in template
  int found = 0;     // its markers whose labels the take has (match_markers: a subject prefix is ignored)
  int markers = 0;   // its markers in all
  double fraction() const { return markers > 0 ? static_cast<double>(found) / markers : 0.0; }
};

// Every built-in template, the best fit for the take first: the one covering more of the take's
// markers (larger `found`) first, then the one with the larger fraction of its own markers found,
// then by name. Take labels that no template has (model outputs such as "LHipAngles", unlabelled
// "*1") change no template's figures, so they never decide the order. A template is not dropped for
// a low fraction: callers apply their own threshold (MarkerCalibrateOptions::min_matched_fraction).
// Throws kinrepair::Error when two take labels match one template marker equally well (two subjects'
// "a:LFHD", "b:LFHD"; see match_markers).
std::vector<TemplateFit> rank_templates(const std::vector<std::string>& take_labels);
std::vector<TemplateFit> rank_templates(const MarkerTake& take);

}  // namespace kinrepair
