# The operator surface: HTTP server (Debian's cpp-httplib), status page, MJPEG preview (libturbojpeg),
# Prometheus metrics and the JSON API. Its page is embedded: assets/ becomes a C++ source at build time.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)

set(ocellus_http_assets
    ${CMAKE_CURRENT_SOURCE_DIR}/assets/index.html
    ${CMAKE_CURRENT_SOURCE_DIR}/assets/app.js
    ${CMAKE_CURRENT_SOURCE_DIR}/assets/style.css)
set(ocellus_http_assets_cpp ${CMAKE_CURRENT_BINARY_DIR}/generated/http_assets.cpp)
add_custom_command(
    OUTPUT ${ocellus_http_assets_cpp}
    COMMAND ${CMAKE_COMMAND} -DOUT=${ocellus_http_assets_cpp} "-DFILES=${ocellus_http_assets}"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
    DEPENDS ${ocellus_http_assets} ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
    COMMENT "Embedding the status page"
    VERBATIM)

add_library(ocellus_app_http STATIC
    metrics.cpp
    overlay.cpp
    overlay_draw.cpp
    overlay_mot.cpp
    overlay_panorama.cpp
    overlay_sar.cpp
    overlay_slam.cpp
    preview.cpp
    recorder.cpp
    surface.cpp
    ${ocellus_http_assets_cpp})
target_link_libraries(ocellus_app_http
    PUBLIC ocellus_app_runtime
    PRIVATE ocellus_options PkgConfig::HTTPLIB PkgConfig::TURBOJPEG opencv_imgproc)
