"""A J1939 stack reassembles a plan's body: can-j1939 (python-can-j1939) as the TP responder on a virtual bus.

can-j1939 is not a dependency of the project; the test runs where it is installed (it was checked with
2.0.12) and is skipped elsewhere. It speaks J1939-21 TP only (no ISO 11783-3 ETP), so the plan is a short one.
"""

from __future__ import annotations

import time
from typing import Any

import pytest

from tests.bridge.bus_helpers import virtual_settings
from tests.bridge.transfer_harness import VEHICLE, new_sender, reference_payload
from worksite_engine.bridge.bus.link import CanLink

j1939: Any = pytest.importorskip("j1939")


@pytest.mark.parametrize("packets_per_cts", [1, 255])
def test_a_j1939_stack_reassembles_a_short_plan_sent_over_tp(packets_per_cts: int) -> None:
    settings = virtual_settings()
    received: list[tuple[int, int, bytes]] = []
    ecu = j1939.ElectronicControlUnit(max_cmdt_packets=packets_per_cts)
    ecu.connect(interface="virtual", channel=settings.channel)
    name = j1939.Name(arbitrary_address_capable=0, industry_group=j1939.Name.IndustryGroup.Industrial,
                      vehicle_system_instance=1, vehicle_system=1, function=1, function_instance=1, ecu_instance=1,
                      manufacturer_code=666, identity_number=1)  # fmt: skip
    ca = j1939.ControllerApplication(name, VEHICLE, bypass_address_claim=True)
    ecu.add_ca(controller_application=ca)
    ecu.subscribe(lambda priority, pgn, source, timestamp, data: received.append((pgn, source, bytes(data))))
    ca.start()
    sender = new_sender(plan_id=50, payload=reference_payload()[: 8 + 24 * 60])  # 1,450 bytes: TP
    try:
        with CanLink(settings) as link:
            link.send_all(sender.start(time.monotonic()))
            end_s = time.monotonic() + 20
            while not any(pgn == 0x1EF00 for pgn, _, _ in received) and time.monotonic() < end_s:
                frame = link.recv(0.001)
                now_s = time.monotonic()
                if frame is not None:
                    link.send_all(sender.on_frame(frame, now_s))
                link.send_all(sender.on_tick(now_s))
    finally:
        ca.stop()
        ecu.disconnect()
    bodies = [data for pgn, source, data in received if pgn == 0x1EF00 and source == 0x80]
    assert bodies == [sender.body] and sender.chunks_retransmitted == 0
