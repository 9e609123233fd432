// Built-in templates (see calibrate/template.h).
#include "kinrepair/calibrate/template.h"

#include <string>

#include "kinrepair/core/error.h"
#include "kinrepair/templates/builtin.h"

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
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(*text);
  } catch (const nlohmann::json::parse_error& e) {
    throw FileError(where, FileLocation::byte(static_cast<std::int64_t>(e.byte)), "invalid JSON");
  }
  return subject_from_json(json, where);
}

}  // namespace kinrepair
