"""``worksite gateway``'s core with J1939 manners (issue 26), on SQLite and PostgreSQL and a real virtual CAN bus.

A vehicle whose stored address a lower NAME holds moves (J1939-81); the gateway, which knows its NAME
from its sealed key, sends its plan to where it went and stores its telemetry on the right row. A bus
that stays off fails a delivery with the bus state in the reason.
"""

from __future__ import annotations

import time
from pathlib import Path

from backend.gateway import Gateway
from backend.orm import Job
from backend.vehicle_keys import service_key
from backend.vehicle_orm import Delivery
from tests.bridge.bus_helpers import vehicle_thread, virtual_settings
from tests.bridge.fault_bus import FaultInjectingBus
from tests.bridge.transfer_harness import GATEWAY, VEHICLE, reference_payload
from tests.service.conftest import Service
from worksite_engine.bridge.address_claim import J1939Name, claim_frame
from worksite_engine.bridge.bus.link import CanLink


def _vehicle_and_delivery(service: Service) -> tuple[dict[str, object], int]:
    site = service.post("/api/v1/sites", json={"name": "manners"}).json()["id"]
    vehicle = service.post("/api/v1/vehicles", json={"site_id": site, "name": "l", "can_address": VEHICLE}).json()
    sessions = service.client.app.state.sessions  # type: ignore[attr-defined]
    with sessions() as session:
        job = Job(site_id=site, scenario_id=None)
        session.add(job)
        session.flush()
        delivery = Delivery(
            job_id=job.id, vehicle_id=vehicle["id"], site_id=site, sequence=1, payload=reference_payload()
        )
        session.add(delivery)
        session.commit()
        return vehicle, delivery.id


def test_a_vehicle_moved_by_contention_still_gets_its_plan_and_its_telemetry_row(
    service: Service, tmp_path: Path
) -> None:
    vehicle, delivery_id = _vehicle_and_delivery(service)
    key = bytes.fromhex(str(vehicle["key_hex"]))
    sessions = service.client.app.state.sessions  # type: ignore[attr-defined]
    bus = virtual_settings()
    holder = J1939Name(0, function=0, arbitrary_address_capable=False)  # NAME 0 wins any address
    with CanLink(bus) as other, vehicle_thread(bus, tmp_path / "state.json", key=key) as node:
        other.send(claim_frame(holder, VEHICLE))  # another node takes 0x85 from the vehicle, which moves
        deadline = time.monotonic() + 5
        while (node.address == VEHICLE or not node.manners.ready) and time.monotonic() < deadline:
            time.sleep(0.02)
        moved = node.address
        assert moved != VEHICLE and 0x81 <= moved <= 0xF7
        # A gateway started after the move: its Request for Address Claimed finds the vehicle where it went.
        with CanLink(bus) as gateway_link:
            gateway = Gateway(sessions, gateway_link, GATEWAY, service_keys=service_key(service.settings))
            gateway.claim_address()
            assert gateway.manners.ready and gateway.addresses.current(VEHICLE) == moved
            assert gateway.send_next()
            gateway.listen(1.0)
    row = service.get(f"/api/v1/deliveries/{delivery_id}").json()
    assert row["status"] == "delivered", row["reason"]
    telemetry = service.get(f"{vehicle['url']}/telemetry").json()
    assert telemetry["plan_id"] == delivery_id  # heard from the new address, stored on this vehicle's row


def test_a_bus_that_stays_off_fails_the_delivery_with_the_bus_state(service: Service) -> None:
    _vehicle, delivery_id = _vehicle_and_delivery(service)
    sessions = service.client.app.state.sessions  # type: ignore[attr-defined]
    settings = virtual_settings()
    faulty = FaultInjectingBus(settings.channel)
    with CanLink(settings, bus=faulty) as link:
        gateway = Gateway(sessions, link, GATEWAY, service_keys=service_key(service.settings))
        gateway.claim_address()
        faulty.bus_off()
        gateway.listen(0.05)
        assert "bus-off" in gateway.bus_state
        assert gateway.send_next()
    row = service.get(f"/api/v1/deliveries/{delivery_id}").json()
    assert row["status"] == "failed" and "no answer from the vehicle" in row["reason"] and "bus-off" in row["reason"]
