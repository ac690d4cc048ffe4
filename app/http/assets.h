#pragma once
// The status page's files, embedded in the binary at build time from app/http/assets/ (see
// embed_assets.cmake). The server serves these and nothing else from a path.

#include <cstddef>
#include <string_view>

namespace ocellus {

struct EmbeddedAsset {
    std::string_view path; // "/index.html", "/app.js", ...
    std::string_view content_type;
    std::string_view data;
};

extern const EmbeddedAsset kEmbeddedAssets[];
extern const std::size_t kEmbeddedAssetCount;

} // namespace ocellus
