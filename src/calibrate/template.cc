// Built-in templates (see calibrate/template.h).
#include "kinrepair/calibrate/template.h"

#include <algorithm>
#include <string>

#include "core/json_text.h"
#include "kinrepair/core/error.h"
#include "kinrepair/subject/marker_layout.h"
#include "kinrepair/templates/builtin.h"
#include "subject/subject_json.h"

namespace kinrepair {

Subject load_template(std::string_view name) {
  const auto text = builtin_template(name);
  if (!text) {
    std::string names;
    for (const auto& n : builtin_template_names()) names += (names.empty() ? "" : ", ") + n;
    throw Error("unknown template '" + std::string(name) + "' (available: " + (names.empty() ? "none" : names) +
                ")");
  }
  const std::string where = "template " + std::string(name);
  return subject_from_json(parse_json_text(*text, where), where);
}

std::vector<TemplateFit> rank_templates(const std::vector<std::string>& take_labels) {
  std::vector<TemplateFit> fits;
  MatchOptions options;
  options.allow_missing = true;
  for (const auto& name : builtin_template_names()) {
    const Subject s = load_template(name);
    const MarkerMatch match = match_markers(s.layout, take_labels, options);
    TemplateFit fit;
    fit.name = name;
    fit.markers = s.layout.num_markers();
    fit.found = fit.markers - static_cast<int>(match.missing.size());
    fits.push_back(std::move(fit));
  }
  // found * other.markers vs other.found * markers compares the fractions exactly.
  std::stable_sort(fits.begin(), fits.end(), [](const TemplateFit& a, const TemplateFit& b) {
    if (a.found != b.found) return a.found > b.found;
    const long fa = static_cast<long>(a.found) * b.markers, fb = static_cast<long>(b.found) * a.markers;
    if (fa != fb) return fa > fb;
    return a.name < b.name;
  });
  return fits;
}

std::vector<TemplateFit> rank_templates(const MarkerTake& take) { return rank_templates(take.labels); }

}  // namespace kinrepair
