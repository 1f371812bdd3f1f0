"""Where each vehicle of the gateway's bus is now: the address its NAME claimed, else the one stored for it.

A vehicle is arbitrary-address-capable (J1939-81): when a node with a lower NAME holds its stored
address, it claims another of the vehicles' range. The gateway knows each vehicle's NAME (made from
its key, :func:`worksite_engine.bridge.address_claim.vehicle_name`), so the claims it hears tell it
where to send that vehicle's plans and whose telemetry a frame from the new address is.
"""

from __future__ import annotations

from cryptography.fernet import MultiFernet

from backend.vehicle_keys import ServiceKeyError, unseal
from backend.vehicle_orm import Vehicle
from worksite_engine.bridge.address_claim import J1939Name, vehicle_name


def open_key(keys: MultiFernet | None, vehicle: Vehicle) -> bytes:
    """The vehicle's key, opened with the service key; :class:`ServiceKeyError` with the sentence if it cannot be."""
    if keys is None:
        raise ServiceKeyError("the gateway has no service key to open the vehicle's key (WORKSITE_VEHICLE_KEY_SECRET)")
    return unseal(keys, vehicle.key_sealed, f"vehicle {vehicle.id} ({vehicle.name})")


def names_of(vehicles: list[Vehicle], keys: MultiFernet | None) -> dict[int, int]:
    """NAME value -> stored address, for the vehicles whose keys the service key opens."""
    names: dict[int, int] = {}
    for vehicle in vehicles:
        try:
            names[vehicle_name(open_key(keys, vehicle)).value] = vehicle.can_address
        except ServiceKeyError:
            continue  # its deliveries fail with the sentence; its claims are only not recognised
    return names


class VehicleAddresses:
    def __init__(self) -> None:
        self._moved: dict[int, int] = {}  # stored address -> claimed address, for vehicles that moved
        self._back: dict[int, int] = {}  # claimed address -> stored address

    def learn(self, claimed_by: dict[int, J1939Name], names: dict[int, int]) -> None:
        """From the claims heard (address -> NAME) and this bus's vehicles (NAME value -> stored address)."""
        self._moved = {}
        for address, name in claimed_by.items():
            stored = names.get(name.value)
            if stored is not None and stored != address:
                self._moved[stored] = address
        self._back = {claimed: stored for stored, claimed in self._moved.items()}

    def current(self, stored: int) -> int:
        return self._moved.get(stored, stored)

    def stored(self, source: int) -> int:
        """The stored address of the vehicle that sends from ``source`` (itself when nobody moved there)."""
        if source in self._back:
            return self._back[source]
        return -1 if source in self._moved else source  # a vehicle's old address, now another node's
