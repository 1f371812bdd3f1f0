"""The ``worksite vehicle`` command's arguments. python-can is imported only when the command runs."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from worksite_engine.bridge.address_claim import VEHICLE_ADDRESSES
from worksite_engine.bridge.j1939 import DEFAULT_BITRATE_BIT_S, GATEWAY_ADDRESS


def _address(text: str) -> int:
    value = int(text, 0)
    if value not in VEHICLE_ADDRESSES:  # J1939's self-configurable range, clear of the preassigned 0-127
        raise argparse.ArgumentTypeError(f"{text} is not a vehicle address from 0x81 to 0xF7 (129-247)")
    return value


def add_vehicle_parser(commands: Any) -> None:
    vehicle = commands.add_parser("vehicle", help="a stand-in vehicle on a CAN bus: takes plans, sends telemetry")
    vehicle.add_argument("--bus", required=True, help="interface:channel, e.g. udp_multicast:239.74.163.2")
    vehicle.add_argument("--bitrate", type=int, default=DEFAULT_BITRATE_BIT_S, help="bit/s (default 250000)")
    vehicle.add_argument("--vehicle-id", type=_address, required=True, help="the vehicle's J1939 address, 0x81-0xF7")
    vehicle.add_argument("--key-file", type=Path, required=True, help="the vehicle's key, hexadecimal")
    vehicle.add_argument("--state-file", type=Path, default=None, help="replay memory (default KEY_FILE.state.json)")
    vehicle.add_argument("--gateway-address", type=lambda t: int(t, 0), default=GATEWAY_ADDRESS)
    vehicle.add_argument("--machine", default="reference-midsize")
    vehicle.add_argument("--log", type=Path, default=None, help="write frames sent and received as a candump .log")
    vehicle.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    vehicle.set_defaults(run=_run)


def _run(args: argparse.Namespace) -> int:
    from worksite_engine.bridge.bus.link import CanLink
    from worksite_engine.bridge.bus.settings import parse_bus
    from worksite_engine.bridge.bus.vehicle_process import VehicleNode, read_key

    key = read_key(args.key_file)
    state = args.state_file or args.key_file.with_suffix(".state.json")
    with CanLink(parse_bus(args.bus, args.bitrate), log_path=args.log) as link:
        node = VehicleNode(link, args.vehicle_id, key, state, args.gateway_address, machine=args.machine)
        print(f"vehicle 0x{args.vehicle_id:02X} on {link.settings.label}, state in {state}", flush=True)
        try:
            node.run(args.duration)
        except KeyboardInterrupt:
            pass
    return 0
