#pragma once
/// The JSON reader of scene files, for every JSON clrt reads (scene files, the scene section
/// of .clrt files): linear time, duplicate keys refused, nesting and array lengths bounded,
/// non-finite numbers refused; errors carry the file and the line and column or the key path.
#include <nlohmann/json.hpp>

#include <string>

namespace clrt {

nlohmann::json parse_json(const std::string& text, const std::string& path);

}  // namespace clrt
