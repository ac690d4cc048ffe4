#include "runtime/record.h"

#include "recording/writer.h"
#include "runtime/log.h"
#include "runtime/signals.h"
#include "runtime/sources.h"

namespace ocellus {

namespace {
constexpr int kPollMs = 100;
}

RecordResult run_record(const Config& config, const std::string& output, int64_t frames, Notifier& notifier)
{
    RecordResult result;
    std::string why;
    std::unique_ptr<Camera> camera = open_camera(config, &why);
    if (!camera) {
        result.ok = false;
        result.error = why;
        return result;
    }
    std::unique_ptr<RecordingWriter> writer =
        RecordingWriter::create(output, camera->info(), config.record.fsync, &why);
    if (!writer) {
        result.ok = false;
        result.error = why;
        return result;
    }
    if (camera->start() < 0) {
        result.ok = false;
        result.error = "camera " + camera->info().name + " did not start: " + camera->last_error();
        return result;
    }
    OCELLUS_LOG_INFO("recording %s into %s", camera->info().name.c_str(), output.c_str());
    while (!stop_requested() && (frames == 0 || result.frames_written < static_cast<uint64_t>(frames))) {
        Capture capture;
        const int rc = camera->next(capture, kPollMs);
        if (rc == -EAGAIN) {
            continue;
        }
        if (rc == -ENODATA) {
            break;
        }
        if (rc < 0) {
            result.ok = false;
            result.error = "camera " + camera->info().name + ": " + camera->last_error();
            break;
        }
        if (int wrc = writer->write(capture); wrc < 0) {
            result.ok = false;
            result.error = "recording " + output + ": " + writer->last_error();
            break;
        }
        ++result.frames_written;
        notifier.ready();
        notifier.frame_processed(std::chrono::steady_clock::now());
    }
    camera->stop();
    return result;
}

} // namespace ocellus
