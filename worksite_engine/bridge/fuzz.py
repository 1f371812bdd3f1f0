"""A seeded fuzzer for the vehicle's pure protocol: random frames and mutated valid ones (issue 26, item 4).

Each step feeds :class:`~worksite_engine.bridge.vehicle_protocol.VehicleProtocol` one frame: a random
one (any identifier, any length, biased to the vehicle's own PGN and address), a mutated valid one
(bits flipped, bytes replaced, the identifier's addresses or page changed; half of them with their
CRC-8 or checksum made right again, so the mutation reaches the logic behind the integrity check), or
a valid one from a real gateway (a plan transfer in progress, authenticated commands and setpoints,
queries). The clock moves on, the protocol ticks, simulations it asks for finish or fail, and now and
then it restarts from its own saved state. The same seed gives the same run.

It counts crashes (any exception out of the protocol) and refusals left unanswered: a command, a
setpoint's ``SetpointAuth`` or a query from the gateway, a ``CommandAuth`` from anyone, or a frame from
the gateway on the vehicle's PGN that does not decode, each of which must be acted on or answered
with a ``Result``.
"""

from __future__ import annotations

import random
import traceback
from dataclasses import dataclass, field, replace

from api_schemas.can_bridge import VehicleStateFile
from worksite_engine.bridge import codec
from worksite_engine.bridge.command_sender import QUERY_PLAN, RUN_PLAN, START_STREAM, STOP, FreshnessCounter
from worksite_engine.bridge.errors import FrameError
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import crc8_j1850, j1939_checksum
from worksite_engine.bridge.manifest import build_manifest
from worksite_engine.bridge.secure import command_frames
from worksite_engine.bridge.setpoints import Setpoint, encode_payload
from worksite_engine.bridge.streaming import stream_frames
from worksite_engine.bridge.transfer_sender import PlanSender
from worksite_engine.bridge.vehicle_protocol import VehicleProtocol

GATEWAY, VEHICLE = 0x80, 0x85  # a vehicle in the self-configurable 0x81-0xF7 (decision #882)
KEY = bytes(range(32))
# Shares of the three kinds of frame (random, mutated, valid); valid frames keep a transfer and a
# stream going, so mutated ones meet the protocol in every state.
KIND_WEIGHTS = (0.3, 0.4, 0.3)


@dataclass
class FuzzReport:
    frames: int = 0
    random_frames: int = 0
    mutated_frames: int = 0
    valid_frames: int = 0
    crashes: int = 0
    unanswered_refusals: int = 0
    answers: int = 0
    results_by_code: dict[int, int] = field(default_factory=dict)
    plans_accepted: int = 0
    setpoints_acted: int = 0
    restarts: int = 0
    first_crash: str = ""


def _setpoints(rng: random.Random, count: int) -> list[Setpoint]:
    return [
        Setpoint(k, rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(0, 6.28), 1.0, 0.1, 100.0, 1.0)
        for k in range(count)
    ]


def _fix_integrity(frame: CanFrame) -> CanFrame:
    """The frame with its CRC-8 or J1939 checksum recomputed for its (possibly mutated) bytes and identifier."""
    data = bytearray(frame.data.ljust(8, b"\x00")[:8])
    identifier = frame.arbitration_id
    source, destination = identifier & 0xFF, (identifier >> 8) & 0xFF
    if data[0] in (codec.SETPOINT_POSE, codec.SETPOINT_ATTITUDE, codec.SETPOINT_DRIVE):
        counter = data[7] & 0x0F
        data[7] = counter | (j1939_checksum(bytes(data[:7]), counter, identifier) << 4)
    else:
        data[7] = crc8_j1850(bytes(data[:7]) + bytes((source, destination)))
    return CanFrame(identifier, bytes(data))


class _Gateway:
    """A real gateway's valid traffic: one transfer at a time, commands, setpoints and queries."""

    def __init__(self, rng: random.Random):
        self.rng = rng
        self.counter = FreshnessCounter(KEY, GATEWAY, VEHICLE)
        self.plan_id, self.sequence = 1, 1
        self.sender: PlanSender | None = None
        self.queue: list[CanFrame] = []
        self.sample = 0

    def new_transfer(self, now_s: float) -> None:
        payload = encode_payload(_setpoints(self.rng, self.rng.randint(1, 12)), 10, GATEWAY, VEHICLE)
        # Now and then an old plan id or sequence again (replays), mostly new ones.
        plan_id = self.plan_id if self.rng.random() < 0.1 else self.plan_id + 1
        self.plan_id, self.sequence = plan_id, self.sequence + (0 if self.rng.random() < 0.1 else 1)
        manifest, body = build_manifest(plan_id, self.sequence, payload, KEY, (self.rng.randint(-9, 9), 0))
        self.sender = PlanSender(manifest, body, GATEWAY, VEHICLE)
        self.queue += self.sender.start(now_s)

    def hear(self, answers: list[CanFrame], now_s: float) -> None:
        """The vehicle's answers: to the transfer, and FreshnessSync to the counter (after a restart)."""
        for answer in answers:
            if self.sender is not None:
                self.queue += self.sender.on_frame(answer, now_s)
            if answer.data[:1] == bytes((codec.FRESHNESS_SYNC,)):
                self.counter.on_sync(codec.decode(answer))

    def next_frames(self, now_s: float) -> list[CanFrame]:
        if self.queue:
            return [self.queue.pop(0)]
        choice = self.rng.random()
        if choice < 0.2 or self.sender is None or self.sender.done:
            if self.sender is None or self.sender.done or choice < 0.02:
                self.new_transfer(now_s)
            return [self.queue.pop(0)] if self.queue else []
        if choice < 0.35:
            code = self.rng.choices((RUN_PLAN, STOP, START_STREAM, QUERY_PLAN, 0, 9), (3, 1, 4, 2, 1, 1))[0]
            return command_frames(KEY, code, self.plan_id, self.counter.next(), GATEWAY, VEHICLE)
        if choice < 0.7:
            # Mostly the next sample; now and then one lost, or a stuck or backward counter (a faulty sender).
            self.sample += self.rng.choices((1, 2, 0, -3), (90, 6, 2, 2))[0]
            point = replace(_setpoints(self.rng, 1)[0], sample_index=self.sample % 65536)
            return stream_frames(point, KEY, self.counter.next(), GATEWAY, VEHICLE)
        self.queue += self.sender.on_tick(now_s + 1.0)  # as if its timeout had passed: the manifest again
        return [self.queue.pop(0)] if self.queue else []


def _needs_answer(frame: CanFrame) -> bool:
    """Whether the protocol must act on or answer this frame (see the module's docstring)."""
    identifier = frame.arbitration_id
    if identifier >> 29 or (identifier >> 16) & 0x1FF != 0xEF or (identifier >> 8) & 0xFF != VEHICLE:
        return False
    from_gateway = identifier & 0xFF == GATEWAY
    try:
        decoded = codec.decode(frame)
    except FrameError:
        return from_gateway
    function = decoded.function
    if function == codec.COMMAND_AUTH:
        return True
    if not from_gateway:
        return False
    if function == codec.COMMAND:
        return int(decoded.signals["CmdCode"]) == QUERY_PLAN
    return function in (codec.SETPOINT_AUTH, codec.RESULT, codec.FRESHNESS_SYNC)


def fuzz_vehicle(seed: int, frames: int) -> FuzzReport:
    rng = random.Random(seed)
    report = FuzzReport()
    protocol = VehicleProtocol(VEHICLE, GATEWAY, KEY)
    gateway = _Gateway(rng)
    valid_pool: list[CanFrame] = []
    now_s = 0.0
    while report.frames < frames:
        kind = rng.choices(("random", "mutated", "valid"), KIND_WEIGHTS)[0]
        batch: list[CanFrame]
        if kind == "valid" or not valid_pool:
            batch = gateway.next_frames(now_s)
            valid_pool = (valid_pool + batch)[-256:]
            report.valid_frames += len(batch)
        elif kind == "random":
            batch = [_random_frame(rng)]
            report.random_frames += 1
        else:
            batch = [_mutated(rng, rng.choice(valid_pool))]
            report.mutated_frames += 1
        for frame in batch:
            report.frames += 1
            acted_before = protocol.counts.setpoints_acted + protocol.counts.commands_acted
            try:
                out = protocol.on_frame(frame, now_s)
            except Exception:  # noqa: BLE001 - what the fuzzer is looking for
                report.crashes += 1
                report.first_crash = report.first_crash or traceback.format_exc()
                continue
            acted = protocol.counts.setpoints_acted + protocol.counts.commands_acted > acted_before
            answered = any(answer.data[:1] == bytes((codec.RESULT,)) for answer in out)
            if _needs_answer(frame) and not (answered or acted):
                report.unanswered_refusals += 1
            _count(report, out)
            gateway.hear(out, now_s)
        # Mostly frame times; now and then a pause long enough for the stream's and the loop's watchdogs.
        now_s += rng.choices((0.0005, 0.001, 0.002, 0.01, 0.05, 0.6), (30, 30, 20, 15, 4, 1))[0]
        try:
            _count(report, protocol.on_tick(now_s))
            protocol = _maybe_finish_or_restart(rng, protocol, now_s, report)
        except Exception:  # noqa: BLE001
            report.crashes += 1
            report.first_crash = report.first_crash or traceback.format_exc()
    report.setpoints_acted += protocol.counts.setpoints_acted
    return report


def _count(report: FuzzReport, out: list[CanFrame]) -> None:
    report.answers += len(out)
    for answer in out:
        if answer.data[:1] == bytes((codec.RESULT,)):
            report.results_by_code[answer.data[2]] = report.results_by_code.get(answer.data[2], 0) + 1


def _maybe_finish_or_restart(
    rng: random.Random, protocol: VehicleProtocol, now_s: float, report: FuzzReport
) -> VehicleProtocol:
    while protocol.to_prepare:
        held = protocol.to_prepare.pop(0)
        report.plans_accepted += 1
        if rng.random() < 0.9:
            protocol.plan_prepared(held.manifest.plan_id, rng.uniform(0.0, 5.0), now_s)
        else:
            protocol.plan_failed(held.manifest.plan_id, "fuzzed failure")
    if rng.random() < 0.002:  # a kill and a restart from what was saved (through its JSON, as on disk)
        report.restarts += 1
        report.setpoints_acted += protocol.counts.setpoints_acted
        saved = VehicleStateFile.model_validate_json(protocol.saved().model_dump_json())
        return VehicleProtocol(VEHICLE, GATEWAY, KEY, saved)
    return protocol


def _random_frame(rng: random.Random) -> CanFrame:
    if rng.random() < 0.6:  # the vehicle's own PGN, from the gateway, a stranger or anyone
        source = rng.choice((GATEWAY, 0x99, rng.randrange(256)))
        page = rng.random() < 0.3
        identifier = (rng.randrange(8) << 26) | (int(page) << 24) | (0xEF << 16) | (VEHICLE << 8) | source
    else:
        identifier = rng.getrandbits(29 if rng.random() < 0.95 else 32)
    data = rng.randbytes(rng.choice((8, 8, 8, rng.randrange(0, 9))))
    if rng.random() < 0.4 and data:  # a known multiplexer value, so decoding gets past the first byte
        data = bytes((rng.choice(codec.MANIFESTS + (0x20, 0x21, 0x22, 0x23, 0x30, 0x31, 0x40, 0x41, 0x42, 0x43)),))
        data += rng.randbytes(7)
    frame = CanFrame(identifier, data)
    return _fix_integrity(frame) if rng.random() < 0.3 and len(data) == 8 else frame


def _mutated(rng: random.Random, frame: CanFrame) -> CanFrame:
    data = bytearray(frame.data)
    identifier = frame.arbitration_id
    for _ in range(rng.randint(1, 3)):
        how = rng.random()
        if how < 0.5 and data:
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
        elif how < 0.75 and data:
            data[rng.randrange(len(data))] = rng.randrange(256)
        elif how < 0.85:
            identifier = (identifier & ~0xFF) | rng.choice((0x99, 0x81, rng.randrange(256)))
        elif how < 0.92:
            identifier ^= 1 << 24  # the other data page: a transfer frame read as a chunk, or back
        else:
            data = data[: rng.randrange(len(data) + 1)]
    mutated = CanFrame(identifier, bytes(data))
    return _fix_integrity(mutated) if rng.random() < 0.5 and len(data) == 8 else mutated
