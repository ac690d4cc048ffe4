#pragma once
// The JSON document every host tool writes:
//   {"task": ..., "input": ..., "methods": {name: {metric: value}}, ...}
// so that results of different runs and different tools compare key by key.

#include <nlohmann/json.hpp>

#include <string>

namespace ocellus {

nlohmann::json tool_document(const std::string& task, const std::string& input);

// Writes `doc` to `path` ("-" for stdout); false with a message on stderr when it cannot.
bool write_tool_json(const std::string& path, const nlohmann::json& doc);

} // namespace ocellus
