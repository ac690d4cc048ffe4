#pragma once
// The projector output on DRM/KMS (libdrm): one connector, one CRTC, two dumb XRGB8888 buffers.
//
// open() takes the configured card, or the first /dev/dri/cardN with a connected connector; on it the
// configured connector (by name, "HDMI-A-1", "Virtual-1") or the first connected one; the configured mode
// ("1024x768" or "1024x768@60") or the connector's preferred one; the CRTC its encoder drives, or the
// first one an encoder can drive. It mode-sets a black buffer and remembers the CRTC's previous
// configuration, which close() restores. show() composes into the back buffer, page-flips with an
// event and waits for the event up to flip_timeout_ms; a driver that refuses page flips gets a mode set
// per frame instead (counted as fallbacks). The process must be DRM master: no compositor running.

#include "display/display.h"

#include <memory>
#include <string>

namespace ocellus {

struct DrmDisplayOptions {
    std::string device; // "/dev/dri/card0"; empty: the first card with a connected connector
    std::string connector; // connector name; empty: the first connected one
    std::string mode; // "WxH" or "WxH@Hz"; empty: the preferred mode
    int flip_timeout_ms = 100;
    bool page_flip = true; // false: a mode set per frame (for drivers whose flips misbehave)
};

// 0 with `out` Configured and the black buffer on screen, or a negative errno with *why: -ENODEV when
// there is no DRM device or no connected connector, -EINVAL for a mode or connector not offered (the
// message lists what is), -EACCES when another process is DRM master.
int open_drm_display(const DrmDisplayOptions& options, std::unique_ptr<Display>& out, std::string* why);

} // namespace ocellus
