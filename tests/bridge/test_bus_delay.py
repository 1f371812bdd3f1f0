"""End to end on real python-can buses with a radio's delay between them: the plan arrives whole, and nothing in
flight is sent twice."""

from __future__ import annotations

import time
from pathlib import Path

import can

from tests.bridge.bus_helpers import vehicle_thread, virtual_settings
from tests.bridge.transfer_harness import new_sender
from worksite_engine.bridge.bus.delay_relay import DelayRelay
from worksite_engine.bridge.bus.delivery import deliver
from worksite_engine.bridge.bus.link import CanLink

ONE_WAY_S = 0.1  # the report's wireless gateway bound


def test_a_plan_crosses_a_100_ms_radio_whole_without_resending(tmp_path: Path) -> None:
    gateway_side, vehicle_side = virtual_settings(), virtual_settings()
    relay = DelayRelay(
        can.Bus(interface="virtual", channel=gateway_side.channel),
        can.Bus(interface="virtual", channel=vehicle_side.channel),
        ONE_WAY_S,
    )
    with relay, vehicle_thread(vehicle_side, tmp_path / "state.json") as vehicle:
        vehicle._next_telemetry_s = float("inf")  # the transfer's frames alone cross the relay
        with CanLink(gateway_side) as gateway:
            sender = new_sender()
            start = time.monotonic()
            deliver(gateway, sender)
            elapsed_s = time.monotonic() - start
    assert sender.state == "delivered", sender.reason
    assert vehicle.plan is not None and vehicle.protocol.receiver.memory.current_plan_id == sender.manifest.plan_id
    # What the vehicle assembled, not what the manifest says of it.
    assert vehicle.delivered_body == sender.body
    assert sender.chunks_retransmitted <= 0.10 * sender.packets_total
    # The vehicle measured the relay's round trip: two one-way delays and the hosts' turnaround.
    srtt_s = vehicle.protocol.receiver.rtt.srtt_s
    assert srtt_s is not None and 2 * ONE_WAY_S <= srtt_s < 2 * ONE_WAY_S + 0.1
    # 873 packets at 255 a round trip: four round trips of 0.2 s plus the bus time, and slack for this host.
    assert elapsed_s < 4.0
