#pragma once
// Decoding of SocketCAN error frames (linux/can/error.h) into counters and the controller's bus state.
// Pure: decode_error_frame(frame, state) updates the explicit state and returns what happened.
// The state follows the controller: error-warning and error-passive from the controller-problem
// byte, bus-off from CAN_ERR_BUSOFF, back to active on CAN_ERR_RESTARTED (the kernel's restart after
// bus-off, automatic with restart-ms or by `ip link set canX type can restart`) or on a
// CAN_ERR_CRTL_ACTIVE report.

#include "can/can_bus.h"

namespace ocellus::can {

struct ErrorState {
    BusState bus = BusState::Active;
    CanCounters counters; // only the error fields are touched
};

struct ErrorEvent {
    bool bus_off = false; // entered bus-off with this frame
    bool restarted = false; // left bus-off with this frame
    bool state_changed = false;
};

// `frame.error` must be set; other frames return an empty event and count nothing.
ErrorEvent decode_error_frame(const CanFrame& frame, ErrorState& state);

// Builds the error frames a controller sends, for the virtual bus and for tests.
CanFrame make_bus_off_frame();
CanFrame make_restarted_frame();
CanFrame make_ack_error_frame();
CanFrame make_controller_frame(BusState state); // Warning or Passive (rx and tx), Active

// Error classes a socket asks for (CAN_RAW_ERR_FILTER): everything.
uint32_t all_error_classes();

} // namespace ocellus::can
