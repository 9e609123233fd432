// The page's script (web/dist/report.js), compiled in by cmake/embed_web.cmake.
#pragma once

#include <string_view>

namespace kinrepair::report {

std::string_view web_bundle_js();

}  // namespace kinrepair::report
