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


REASONS = {
    ResultCode.BAD_CRC: "the vehicle found the plan's CRC-32 wrong after reassembly (data altered on the way)",
    ResultCode.BAD_MAC: "the vehicle refused the plan's MAC: the plan was not made with this vehicle's key",
    ResultCode.REPLAYED_PLAN: "the vehicle has already run a plan with this id and refuses it again (replay)",
    ResultCode.STALE_SEQUENCE: "the vehicle runs a newer plan (higher sequence number) than this one",
    ResultCode.BAD_MANIFEST: "the vehicle could not use the plan's manifest (chunk size or count out of range)",
    ResultCode.BUSY: "the vehicle is receiving another plan",
}


def reason_for(code: int) -> str:
    try:
        return REASONS[ResultCode(code)]
    except (ValueError, KeyError):
        return f"the vehicle answered with unknown result code {code}"
