#include "tools/json_out.h"

#include <system_error>

#include <cerrno>
#include <cstdio>
#include <fstream>
#include <iostream>

namespace ocellus {

nlohmann::json tool_document(const std::string& task, const std::string& input)
{
    return {{"task", task}, {"input", input}, {"methods", nlohmann::json::object()}};
}

bool write_tool_json(const std::string& path, const nlohmann::json& doc)
{
    if (path == "-") {
        std::cout << doc.dump(2) << '\n';
        return true;
    }
    std::ofstream out(path);
    if (!out) {
        std::fprintf(stderr, "cannot write %s: %s\n", path.c_str(), std::generic_category().message(errno).c_str());
        return false;
    }
    out << doc.dump(2) << '\n';
    return out.good();
}

} // namespace ocellus
