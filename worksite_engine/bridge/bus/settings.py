"""Which bus to open: interface, channel and bitrate, from the command line or the service's settings."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import can

from worksite_engine.bridge.bus.multicast import GroupMulticastBus
from worksite_engine.bridge.errors import BusSettingsError
from worksite_engine.bridge.j1939 import DEFAULT_BITRATE_BIT_S

# Interfaces tests and the benchmark use, and the real ones the docs describe; python-can knows more.
UNPACED_INTERFACES = ("virtual", "udp_multicast", "socketcand")
KNOWN_INTERFACES = ("virtual", "udp_multicast", "socketcan", "kvaser", "pcan", "slcan", "socketcand")


@dataclass(frozen=True)
class BusSettings:
    interface: str
    channel: str
    bitrate_bit_s: int = DEFAULT_BITRATE_BIT_S
    # A wire (kvaser, pcan, socketcan) paces itself by arbitration; virtual and udp_multicast have no wire and
    # lose bursts (33-39 % unpaced, issue 17), so the link paces them to the bitrate.
    pace: bool = True

    @property
    def label(self) -> str:
        return f"{self.interface}:{self.channel}"


def parse_bus(spec: str, bitrate_bit_s: int = DEFAULT_BITRATE_BIT_S) -> BusSettings:
    """``interface:channel``: ``virtual:site``, ``udp_multicast:239.74.163.2``, ``kvaser:0``, ``socketcan:can0``."""
    interface, sep, channel = spec.partition(":")
    if not sep or not interface or not channel:
        raise BusSettingsError(f"bus {spec!r} is not interface:channel, for example virtual:site or socketcan:can0")
    if interface not in can.VALID_INTERFACES:
        raise BusSettingsError(
            f"CAN interface {interface!r} is not known to python-can; try one of {', '.join(KNOWN_INTERFACES)}"
        )
    if not 10_000 <= bitrate_bit_s <= 1_000_000:
        raise BusSettingsError(f"a bitrate of {bitrate_bit_s} bit/s is outside classic CAN's 10 kbit/s to 1 Mbit/s")
    return BusSettings(interface, channel, bitrate_bit_s, pace=interface in UNPACED_INTERFACES)


def open_bus(settings: BusSettings) -> can.BusABC:
    options: dict[str, Any] = {}
    if settings.interface in ("kvaser", "pcan", "slcan", "socketcand"):
        options["bitrate"] = settings.bitrate_bit_s
    if settings.interface == "udp_multicast":
        options["hop_limit"] = 1  # stay on the host (or the network namespace)
    try:
        if settings.interface == "udp_multicast":  # one bus per group, without echoes (bus/multicast.py)
            return GroupMulticastBus(settings.channel, **options)
        return can.Bus(interface=settings.interface, channel=settings.channel, **options)
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise BusSettingsError(f"cannot open CAN bus {settings.label}: {exc}") from exc
