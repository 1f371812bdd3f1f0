"""The vehicle's answers to a plan transfer (the DBC's ResCode value table) and what they mean to a site manager."""

from __future__ import annotations

from enum import IntEnum


class ResultCode(IntEnum):
    ACCEPTED = 0
    BAD_CRC = 1
    BAD_MAC = 2
    REPLAYED_PLAN = 3
    STALE_SEQUENCE = 4
    BAD_MANIFEST = 5
    BUSY = 6
    # Authentication, safe states and refusals (issue 26, secure.py and vehicle_protocol.py).
    BAD_AUTH = 7
    STARTED = 8
    NOT_RUN = 9
    HELD = 10
    BAD_PAYLOAD = 11
    BAD_FRAME = 12
    BAD_COMMAND = 13
    WRONG_SOURCE = 14


# Answers that mean the vehicle holds the plan (whether it runs it is the plan's run status, plan_start.py).
TRANSFERRED_CODES = (ResultCode.ACCEPTED, ResultCode.STARTED, ResultCode.NOT_RUN, ResultCode.HELD)

REASONS = {
    ResultCode.BAD_CRC: "the vehicle found the plan's CRC-32 wrong after reassembly (data altered on the way)",
    ResultCode.BAD_MAC: "the vehicle refused the plan's MAC: the plan was not made with this vehicle's key",
    ResultCode.REPLAYED_PLAN: "the vehicle has already run a plan with this id and refuses it again (replay)",
    ResultCode.STALE_SEQUENCE: "the vehicle runs a newer plan (higher sequence number) than this one",
    ResultCode.BAD_MANIFEST: "the vehicle could not use the plan's manifest (chunk size or count out of range)",
    ResultCode.BUSY: "the vehicle is receiving another plan",
    ResultCode.BAD_AUTH: "the vehicle refused the message's MAC or freshness: it was not made with this vehicle's key, "
    "or it is a replay",
    ResultCode.STARTED: "the vehicle runs the plan",
    ResultCode.NOT_RUN: "the vehicle took the plan but did not run it (it failed to prepare, or was stopped or "
    "restarted before it started)",
    ResultCode.HELD: "the vehicle took the plan but holds a safe stop; only an authenticated RunPlan or StartStream "
    "releases it",
    ResultCode.BAD_PAYLOAD: "the vehicle could not read the plan's setpoints (made for another gateway address?)",
    ResultCode.BAD_FRAME: "the vehicle could not read a frame (its CRC, checksum or layout is wrong)",
    ResultCode.BAD_COMMAND: "the vehicle refused the command (unknown code, or no such plan)",
    ResultCode.WRONG_SOURCE: "the vehicle takes plans and commands only from its own gateway's address; this "
    "gateway's address is not the one the vehicle was given",
}


def reason_for(code: int) -> str:
    try:
        return REASONS[ResultCode(code)]
    except (ValueError, KeyError):
        return f"the vehicle answered with unknown result code {code}"
