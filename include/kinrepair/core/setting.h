// Setting: one named option value, for reports that list what a run was configured with (the repair
// report's "settings"), without the library's public headers depending on a JSON library.
#pragma once

#include <string>
#include <variant>
#include <vector>

namespace kinrepair {

struct Setting {
  std::string name;
  std::variant<bool, int, double, std::string, std::vector<std::string>> value;
};

}  // namespace kinrepair
