// JSON text for files and reports that may hold user-given strings (file names).
#pragma once

#include <nlohmann/json.hpp>

#include <string>

namespace segcat {

// JSON text of `j` (indent < 0: one line) with invalid UTF-8 — a file name that is not UTF-8 —
// replaced by U+FFFD, where nlohmann::json::dump() would throw an exception naming no file.
std::string toJsonText(const nlohmann::json& j, int indent = -1);

}  // namespace segcat
