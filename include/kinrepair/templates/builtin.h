// Built-in marker-set templates (Subject JSON files from templates/, compiled into the library).
//
// Each template is a kinrepair-subject JSON (see subject/subject.h) that the project produced
// with its own code; templates/README.md gives the command that made each one.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace kinrepair {

// The JSON text of the built-in template `name` (e.g. "cmu41"), or nullopt.
std::optional<std::string_view> builtin_template(std::string_view name);

// Names of all built-in templates, sorted.
std::vector<std::string> builtin_template_names();

}  // namespace kinrepair
