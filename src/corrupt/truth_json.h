// The truth file's JSON values (internal: the public API is truth_file_text / read_truth of
// corrupt/corrupt.h).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "kinrepair/corrupt/corrupt.h"

namespace kinrepair {

nlohmann::json truth_to_json(const Truth& truth);
// Throws FileError(path_for_messages, ..., "<JSON pointer>: <what was expected>") for another format or
// version, missing fields, intervals out of range or overlapping.
Truth truth_from_json(const nlohmann::json& json, const std::string& path_for_messages);

}  // namespace kinrepair
