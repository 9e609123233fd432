// Built-in subject templates (templates/*.json, see templates/README.md) as Subjects.
#pragma once

#include <string_view>

#include "kinrepair/subject/subject.h"

namespace kinrepair {

// The built-in template `name` (e.g. "cmu41": the CMU 41-marker set on the CMU 31-joint skeleton,
// labels without subject prefix). Throws kinrepair::Error "unknown template 'x' (available: ...)"
// listing the built-in names, and FileError when the embedded JSON is not a valid subject.
Subject load_template(std::string_view name);

}  // namespace kinrepair
