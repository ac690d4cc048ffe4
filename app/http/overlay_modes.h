#pragma once
// The overlays that live in a file of their own (overlay_<mode>.cpp); make_overlay() picks them.

#include "http/overlay.h"

#include <memory>

namespace ocellus {

class MotProcessor;
class PanoramaProcessor;
class SarProcessor;
class SlamProcessor;

std::unique_ptr<ModeOverlay> make_sar_overlay(SarProcessor& sar);
std::unique_ptr<ModeOverlay> make_slam_overlay(SlamProcessor& slam);
std::unique_ptr<ModeOverlay> make_mot_overlay(MotProcessor& mot);
std::unique_ptr<ModeOverlay> make_panorama_overlay(PanoramaProcessor& panorama);

} // namespace ocellus
