#include "modes/modes.h"

#include "modes/agv.h"
#include "modes/head.h"
#include "modes/monitor.h"
#include "modes/mot.h"
#include "modes/panorama.h"
#include "modes/sar.h"
#include "modes/slam.h"

namespace ocellus {

std::unique_ptr<ModeProcessor> make_processor(const std::string& mode, std::string* why)
{
    if (mode == "monitor") {
        return std::make_unique<MonitorProcessor>();
    }
    if (mode == "agv") {
        return std::make_unique<AgvProcessor>();
    }
    if (mode == "head") {
        return std::make_unique<HeadProcessor>();
    }
    if (mode == "mot") {
        return std::make_unique<MotProcessor>();
    }
    if (mode == "slam") {
        return std::make_unique<SlamProcessor>();
    }
    if (mode == "sar") {
        return std::make_unique<SarProcessor>();
    }
    if (mode == "panorama") {
        return std::make_unique<PanoramaProcessor>();
    }
    *why =
        "general.mode: the \"" + mode + "\" mode is not part of this build yet (available: " + available_modes() + ")";
    return nullptr;
}

const char* available_modes()
{
    return "monitor agv head mot panorama sar slam";
}

} // namespace ocellus
