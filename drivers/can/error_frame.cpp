#include "can/error_frame.h"

#include <linux/can.h>
#include <linux/can/error.h>

namespace ocellus::can {

namespace {

void enter(ErrorState& state, BusState next, ErrorEvent& ev)
{
    if (state.bus == next) {
        return;
    }
    ev.state_changed = true;
    switch (next) {
    case BusState::Warning: ++state.counters.error_warning; break;
    case BusState::Passive: ++state.counters.error_passive; break;
    case BusState::BusOff:
        ++state.counters.bus_off;
        ev.bus_off = true;
        break;
    case BusState::Active: break;
    }
    state.bus = next;
}

CanFrame error_frame(uint32_t cls)
{
    CanFrame f;
    f.error = true;
    f.id = cls;
    f.len = CAN_ERR_DLC;
    return f;
}

} // namespace

ErrorEvent decode_error_frame(const CanFrame& frame, ErrorState& state)
{
    ErrorEvent ev;
    if (!frame.error) {
        return ev;
    }
    CanCounters& c = state.counters;
    ++c.error_frames;
    const uint32_t cls = frame.id & CAN_ERR_MASK;
    const uint8_t* d = frame.data.data();

    if (cls & CAN_ERR_TX_TIMEOUT) {
        ++c.tx_timeouts;
    }
    if (cls & CAN_ERR_LOSTARB) {
        ++c.lost_arbitration;
    }
    if (cls & CAN_ERR_PROT) {
        ++c.protocol_errors;
    }
    if (cls & CAN_ERR_TRX) {
        ++c.transceiver_errors;
    }
    if (cls & CAN_ERR_ACK) {
        ++c.ack_errors;
    }
    if (cls & CAN_ERR_BUSERROR) {
        ++c.bus_errors;
    }
    if (cls & CAN_ERR_CRTL) {
        ++c.controller_problems;
        const uint8_t ctrl = frame.len > 1 ? d[1] : 0;
        if (state.bus != BusState::BusOff) {
            if (ctrl & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) {
                enter(state, BusState::Passive, ev);
            } else if (ctrl & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) {
                enter(state, BusState::Warning, ev);
            } else if (ctrl & CAN_ERR_CRTL_ACTIVE) {
                enter(state, BusState::Active, ev);
            }
        } else if (ctrl & CAN_ERR_CRTL_ACTIVE) {
            enter(state, BusState::Active, ev);
            ev.restarted = true;
            ++c.restarts;
        }
    }
    if (cls & CAN_ERR_BUSOFF) {
        enter(state, BusState::BusOff, ev);
    }
    if ((cls & CAN_ERR_RESTARTED) && state.bus == BusState::BusOff) {
        enter(state, BusState::Active, ev);
        ev.restarted = true;
        ++c.restarts;
    }
    return ev;
}

CanFrame make_bus_off_frame()
{
    return error_frame(CAN_ERR_BUSOFF);
}
CanFrame make_restarted_frame()
{
    return error_frame(CAN_ERR_RESTARTED);
}

CanFrame make_ack_error_frame()
{
    return error_frame(CAN_ERR_ACK);
}

CanFrame make_controller_frame(BusState state)
{
    CanFrame f = error_frame(CAN_ERR_CRTL);
    switch (state) {
    case BusState::Warning: f.data[1] = CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING; break;
    case BusState::Passive: f.data[1] = CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE; break;
    case BusState::Active: f.data[1] = CAN_ERR_CRTL_ACTIVE; break;
    case BusState::BusOff: return make_bus_off_frame();
    }
    return f;
}

uint32_t all_error_classes()
{
    return CAN_ERR_MASK;
}

} // namespace ocellus::can
