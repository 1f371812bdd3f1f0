"""The ``worksite vehicle`` command's arguments. python-can is imported only when the command runs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from worksite_engine.bridge.address_claim import VEHICLE_ADDRESSES
from worksite_engine.bridge.j1939 import DEFAULT_BITRATE_BIT_S, GATEWAY_ADDRESS

# action -> the DBC's CmdCode (command_sender.py)
_ACTIONS = {"run-plan": 1, "stop": 2, "start-stream": 3, "query": 4}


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
    command = commands.add_parser(
        "vehicle-command", help="send a vehicle an authenticated RunPlan, Stop or StartStream (or a QueryPlan)"
    )
    command.add_argument("action", choices=tuple(_ACTIONS), help="what to send")
    command.add_argument("--bus", required=True, help="interface:channel, e.g. udp_multicast:239.74.163.2")
    command.add_argument("--bitrate", type=int, default=DEFAULT_BITRATE_BIT_S, help="bit/s (default 250000)")
    command.add_argument("--vehicle-id", type=_address, required=True, help="the vehicle's J1939 address, 1-127")
    command.add_argument("--key-file", type=Path, required=True, help="the vehicle's key, hexadecimal")
    command.add_argument("--plan-id", type=int, default=0, help="the plan (delivery id) for run-plan and query")
    command.add_argument(
        "--gateway-address", type=lambda t: int(t, 0), default=GATEWAY_ADDRESS, help="sent from (the vehicle's gateway)"
    )
    command.set_defaults(run=_run_command)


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


def _run_command(args: argparse.Namespace) -> int:
    from worksite_engine.bridge.bus.exchange import run_exchange
    from worksite_engine.bridge.bus.link import CanLink
    from worksite_engine.bridge.bus.settings import parse_bus
    from worksite_engine.bridge.bus.vehicle_process import read_key
    from worksite_engine.bridge.command_sender import CommandSender, FreshnessCounter, StartWatcher, WatchConfig

    key = read_key(args.key_file)
    code = _ACTIONS[args.action]
    with CanLink(parse_bus(args.bus, args.bitrate)) as link:
        if args.action == "query":
            # One answer is enough: the watcher stops at the first that is not "still preparing".
            watcher = StartWatcher(args.plan_id, args.gateway_address, args.vehicle_id, WatchConfig(limit_s=2.0))
            run_exchange(link, watcher)
            print(f"vehicle 0x{args.vehicle_id:02X}, plan {args.plan_id}: {watcher.reason or 'started'}")
            return 0
        sender = CommandSender(FreshnessCounter(key, args.gateway_address, args.vehicle_id), code, args.plan_id)
        run_exchange(link, sender)
    if sender.state != "done":
        print(f"worksite vehicle-command: error: {sender.reason}", file=sys.stderr)
        return 1
    answer = sender.result.name if sender.result is not None else "?"
    print(f"vehicle 0x{args.vehicle_id:02X}: {args.action}: {answer}")
    return 0
