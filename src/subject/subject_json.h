// The subject file's JSON values (internal: the public API is subject_file_text / parse_subject of
// subject/subject.h; the templates and the tests use the values themselves).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "kinrepair/subject/subject.h"

namespace kinrepair {

// Serialisation (format of subject/subject.h). Doubles are written so that they read back bit-identical.
nlohmann::json subject_to_json(const Subject& subject);
// Throws FileError(path_for_messages, ..., "<JSON pointer>: <what was expected>") for another
// format or version, missing fields, wrong types, non-finite numbers, unknown or duplicate joint
// names, parents that are not earlier joints, and what Subject::validate rejects.
Subject subject_from_json(const nlohmann::json& json, const std::string& path_for_messages);

}  // namespace kinrepair
