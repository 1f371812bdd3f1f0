"""The controller-health state machine, step by step: error frames and refused sends in, states and waits out."""

from __future__ import annotations

import errno

from worksite_engine.bridge.bus_health import (
    CAN_ERR_BUSOFF,
    CAN_ERR_CRTL,
    CAN_ERR_CRTL_ACTIVE,
    CAN_ERR_CRTL_RX_PASSIVE,
    CAN_ERR_CRTL_TX_WARNING,
    CAN_ERR_RESTARTED,
    FIRST_BUS_OFF_PROBE_S,
    FIRST_QUEUE_WAIT_S,
    MAX_QUEUE_WAIT_S,
    BusHealth,
)


def _status(bits: int) -> bytes:
    return bytes((0, bits, 0, 0, 0, 0, 0, 0))


def test_warning_passive_and_back_to_active_from_error_frames() -> None:
    health = BusHealth()
    health.on_error_frame(CAN_ERR_CRTL, _status(CAN_ERR_CRTL_TX_WARNING), 0.0)
    assert health.state == "warning" and health.may_send(0.0)
    health.on_error_frame(CAN_ERR_CRTL, _status(CAN_ERR_CRTL_RX_PASSIVE), 0.1)
    assert health.state == "error_passive" and health.may_send(0.1) and "error-passive" in health.report()
    health.on_error_frame(CAN_ERR_CRTL, _status(CAN_ERR_CRTL_ACTIVE), 0.2)
    assert health.state == "active" and health.report() == "CAN bus active"


def test_a_full_queue_backs_off_doubling_to_its_cap_and_recovers_on_a_send() -> None:
    health = BusHealth()
    waits = []
    for _ in range(8):
        health.on_send_refused(errno.ENOBUFS, "No buffer space available", 0.0)
        waits.append(health.wait_s(0.0))
    assert waits[0] == FIRST_QUEUE_WAIT_S and waits[1] == 2 * FIRST_QUEUE_WAIT_S and waits[-1] == MAX_QUEUE_WAIT_S
    assert health.state == "tx_queue_full" and not health.may_send(0.0)
    health.on_sent()
    assert health.state == "active" and health.may_send(0.0)


def test_bus_off_holds_sends_until_its_probe_and_a_restart_clears_it() -> None:
    health = BusHealth()
    health.on_error_frame(CAN_ERR_BUSOFF, bytes(8), 1.0)
    assert health.state == "bus_off" and not health.may_send(1.0)
    assert health.may_send(1.0 + FIRST_BUS_OFF_PROBE_S)
    probe_s = 1.0 + FIRST_BUS_OFF_PROBE_S
    health.on_send_refused(errno.ENOBUFS, "No buffer space available", probe_s)
    assert abs(health.wait_s(probe_s) - 2 * FIRST_BUS_OFF_PROBE_S) < 1e-9  # a failed probe: the next waits double
    health.on_error_frame(CAN_ERR_RESTARTED, bytes(8), 1.5)
    assert health.state == "active" and health.counts.bus_offs == 1


def test_an_interface_that_is_down_is_bus_off_with_the_reason() -> None:
    health = BusHealth()
    health.on_send_refused(errno.ENETDOWN, "Network is down", 0.0)
    assert health.state == "bus_off" and "interface is down" in health.report()
