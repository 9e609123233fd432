#include "kinrepair/neural/model_fit.h"

#include <algorithm>
#include <vector>

#include <fmt/format.h>

namespace kinrepair {

std::string model_misfit(const NeuralModel& model, const Subject& subject) {
  std::vector<std::string> missing;
  for (const auto& label : model.markers)
    if (subject.layout.find(label) < 0) missing.push_back("marker " + label);
  for (const auto& joint : model.joints)
    if (subject.skeleton.find_joint(joint) < 0) missing.push_back("joint " + joint);
  if (missing.empty()) return "";
  return fmt::format("{} of the model's markers and joints are not in the subject ({}{})", missing.size(),
                     fmt::join(missing.begin(), missing.begin() + std::min<std::size_t>(missing.size(), 5), ", "),
                     missing.size() > 5 ? ", ..." : "");
}

}  // namespace kinrepair
