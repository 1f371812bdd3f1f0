"""Every cycle solves: the solve ladder behind :func:`solve_cycle`.

A site's cost table needs a verified optimal cycle for every dig face and dump point, so one hard
geometry must not leave a hole. The ladder, in the pile's frame (:mod:`.pile_frame`), tries in turn:

1. the direct starts of :func:`.loading_cycle.solve_cycle_in_frame`: the caller's warm start, if
   any; the solved neighbour's trajectory as a primal start, if one is given (the nearest candidate
   of a site solved before: the same face with another dump, or the same dump with another face);
   the geometric guess; a monotone restart from its last iterate; the separately solved phases (the
   report's sec. 2.2.3 method);
2. continuation from a solved neighbour: the given ``neighbour``, else the same cycle with the
   truck where the report's scene puts it (14 m back from the toe and 4 m aside, on the target's
   side). The dump pose and the payload are then moved towards the target in steps, each warm-started
   from the last and restarted monotone if it fails, never cold; a step that fails is halved, up to
   ``MAX_CONTINUATION_SOLVES`` solves in all. Only the target's own verified solution is handed back.

It gives up only with every rung's reason. Impossible cycles never reach it: they are refused
first, with a sentence, by :func:`.cycle_checks.check_cycle_scenario`.

Iteration budgets decide every rung (the scenario's ``solver.max_iterations`` cold,
:data:`.problem.WARM_MAX_ITERATIONS` warm), so the ladder's result depends on its inputs alone. The
wall-clock safety net (``solver.max_wall_time_s`` per IPOPT call) only catches a machine slowed past
all reason: a rung it stops ends the climb (a later rung's answer would then depend on the load), and
the whole ladder is climbed once more from the same inputs; a second stop is handed back as a transient
failure (:attr:`.solution.CycleSolution.safety_stopped`), which callers never store (decision #781).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from api_schemas.cycle_scenario import CycleScenario
from worksite_engine.optimal_control.cycle_checks import check_cycle_scenario
from worksite_engine.optimal_control.cycle_scene import pile_heights_m
from worksite_engine.optimal_control.gears import CumulativeIterations
from worksite_engine.optimal_control.loading_cycle import problem_structure_key, solve_cycle_in_frame
from worksite_engine.optimal_control.pile_frame import PileFrame
from worksite_engine.optimal_control.problem import NEIGHBOUR_OPTIONS, WARM_MAX_ITERATIONS, IterationListener
from worksite_engine.optimal_control.solution import CycleSolution, SolveRung

# The report's scene (sec. 4.2.2) in the pile's frame: the truck 14 m back and 4 m to the side of the
# toe, facing across the loader's way out. Mirrored to the target's side of the pile's axis.
HOME_DUMP_BACK_M, HOME_DUMP_SIDE_M = 14.0, 4.0
# Continuation: the first try moves the dump in this many equal steps; a failed step is halved, and
# the whole continuation stops after this many solves.
CONTINUATION_STEPS = 3
MAX_CONTINUATION_SOLVES = 10
# Climbs of the whole ladder after one the safety net stopped: the same inputs, so the same answer if it
# finishes; a second stop means the machine is overloaded, and the caller hears it (decision #783).
SAFETY_RETRIES = 1
# What, besides a scenario, decides the ladder's answer: stored answers are keyed with it, so a change
# here makes them miss and be solved again rather than reused.
LADDER_BUDGETS = {
    "warm_max_iterations": WARM_MAX_ITERATIONS,
    "continuation_steps": CONTINUATION_STEPS,
    "max_continuation_solves": MAX_CONTINUATION_SOLVES,
    "neighbour_options": NEIGHBOUR_OPTIONS,
}


# Neighbour distance (nearest_neighbour): metres of dump offset per radian of dump heading, per metre of
# mean pile-height difference and per unit of relative payload difference. Judgement: a radian of turn at
# the dump changes the V about as much as moving the truck 3 m; the pile's shape and the payload change the
# dig, which the solves found harder to carry across than the transport.
HEADING_WEIGHT_M_PER_RAD = 3.0
SHAPE_WEIGHT = 10.0
PAYLOAD_WEIGHT_M = 10.0
# The pile's heights are compared over this depth into the face (about a bucket's reach and a half).
SHAPE_DEPTH_M = 4.0


def neighbour_distance(a: CycleScenario, b: CycleScenario) -> float:
    """How far apart two cycles are for a solve (in each one's pile frame): the dump's offset, its heading,
    the pile's shape and the payload; infinite when they do not share one built problem."""
    if problem_structure_key(a) != problem_structure_key(b):
        return math.inf
    pa, pb = PileFrame.of(a).scenario_in_frame(a), PileFrame.of(b).scenario_in_frame(b)
    offset_m = math.hypot(pa.dump.x_m - pb.dump.x_m, pa.dump.y_m - pb.dump.y_m)
    turn_rad = abs(_wrapped_rad(pa.dump.heading_rad - pb.dump.heading_rad))
    depths = np.linspace(0.0, SHAPE_DEPTH_M, 41)
    shape_m = float(np.mean(np.abs(pile_heights_m(a, depths) - pile_heights_m(b, depths))))
    payload = abs(a.payload_kg - b.payload_kg) / max(a.payload_kg, b.payload_kg)
    return offset_m + HEADING_WEIGHT_M_PER_RAD * turn_rad + SHAPE_WEIGHT * shape_m + PAYLOAD_WEIGHT_M * payload


def nearest_neighbour(
    target: CycleScenario, solved: Sequence[tuple[CycleScenario, CycleSolution]]
) -> tuple[CycleScenario, CycleSolution] | None:
    """The verified solve nearest ``target`` (neighbour_distance; the earliest of equals), if any shares its problem."""
    best: tuple[float, tuple[CycleScenario, CycleSolution]] | None = None
    for candidate in solved:
        if not candidate[1].verified:
            continue
        distance = neighbour_distance(target, candidate[0])
        if math.isfinite(distance) and (best is None or distance < best[0]):
            best = (distance, candidate)
    return None if best is None else best[1]


def _wrapped_rad(angle_rad: float) -> float:
    return math.atan2(math.sin(angle_rad), math.cos(angle_rad))


def _between(start: CycleScenario, end: CycleScenario, share: float) -> CycleScenario:
    """The cycle a ``share`` of the way from ``start`` to ``end`` (dump pose and payload; headings the short way)."""
    a, b = start.dump, end.dump
    turn = _wrapped_rad(b.heading_rad - a.heading_rad)
    dump = b.model_copy(
        update={
            "x_m": a.x_m + share * (b.x_m - a.x_m),
            "y_m": a.y_m + share * (b.y_m - a.y_m),
            "heading_rad": a.heading_rad + share * turn,
        }
    )
    payload = start.payload_kg + share * (end.payload_kg - start.payload_kg)
    return end.model_copy(update={"dump": dump, "payload_kg": payload, "gear_selection": "fixed"})


def home_scenario(target: CycleScenario) -> CycleScenario:
    """``target`` (in the pile's frame) with the truck where the report's scene has it, on the target's side."""
    heading = target.pile.heading_rad
    side = 1.0 if _side_of_axis(target) >= 0.0 else -1.0
    back_x, back_y = -math.cos(heading), -math.sin(heading)
    left_x, left_y = -math.sin(heading), math.cos(heading)
    dump = target.dump.model_copy(
        update={
            "x_m": target.pile.x_m + HOME_DUMP_BACK_M * back_x + side * HOME_DUMP_SIDE_M * left_x,
            "y_m": target.pile.y_m + HOME_DUMP_BACK_M * back_y + side * HOME_DUMP_SIDE_M * left_y,
            "heading_rad": heading - side * math.pi / 2,  # facing back across the way out
        }
    )
    return target.model_copy(update={"dump": dump, "gear_selection": "fixed"})


def _side_of_axis(scenario: CycleScenario) -> float:
    """Positive when the dump lies left of the pile's axis (seen facing the pile), negative right."""
    heading = scenario.pile.heading_rad
    dx, dy = scenario.dump.x_m - scenario.pile.x_m, scenario.dump.y_m - scenario.pile.y_m
    return math.cos(heading) * dy - math.sin(heading) * dx


def _continue(
    seed_scenario: CycleScenario,
    seed: CycleSolution,
    target: CycleScenario,
    listener: IterationListener | None,
) -> tuple[CycleSolution | None, str]:
    """Walk from a solved ``seed`` to ``target`` (both in the pile's frame): the target's verified solution,
    or None if the walk did not reach it, and what happened; a step that was stopped (cancelled, or by the
    safety net) is handed back as it is. A solution of a point short of the target is never handed back
    as the target's."""
    reached, previous, step = 0.0, seed, 1.0 / CONTINUATION_STEPS
    solves, message = 0, ""
    while solves < MAX_CONTINUATION_SOLVES:
        share = min(1.0, reached + step)
        scenario = target if share >= 1.0 else _between(seed_scenario, target, share)
        trial = solve_cycle_in_frame(scenario, warm_start=previous, on_iteration=listener, fall_back=False)
        solves += 1
        if trial.stopped:  # handed back as it is: the caller must see why it stopped
            trial.message = f"continuation stopped at {100 * reached:.0f} % of the way: {trial.message}"
            return trial, "stopped"
        if trial.verified:
            if share >= 1.0:
                return trial, f"continuation from a solved neighbour in {solves} solves"
            reached, previous = share, trial
            continue
        message = trial.message
        step /= 2.0
    return None, f"continuation reached {100 * reached:.0f} % of the way in {solves} solves: {message}"


def solve_cycle(
    scenario: CycleScenario,
    warm_start: CycleSolution | None = None,
    on_iteration: IterationListener | None = None,
    neighbour: tuple[CycleScenario, CycleSolution] | None = None,
) -> CycleSolution:
    """Solve, judge and verify ``scenario`` (site coordinates), climbing the ladder (module docstring).

    ``warm_start`` is any earlier solution of the same machine, pile and material, whatever its
    geometry (solutions live in the pile's frame); ``neighbour`` is a solved scenario and its
    solution to continue from if the direct starts fail.
    """
    started = time.perf_counter()
    check_cycle_scenario(scenario)  # refusals speak in the site's own coordinates
    frame = PileFrame.of(scenario)
    target = frame.scenario_in_frame(scenario)
    listener = CumulativeIterations(on_iteration) if on_iteration is not None else None
    solution = _climb(target, warm_start, listener, neighbour)
    for retry in range(SAFETY_RETRIES):
        if not solution.safety_stopped:
            break
        first = solution.message
        solution = _climb(target, warm_start, listener, neighbour)
        solution.message = f"{solution.message} (on climb {retry + 2} of the ladder; climb {retry + 1}: {first})"
    return _placed(solution, frame, started)


def _climb(
    target: CycleScenario,
    warm_start: CycleSolution | None,
    listener: IterationListener | None,
    neighbour: tuple[CycleScenario, CycleSolution] | None,
) -> CycleSolution:
    """One climb of the ladder for ``target`` (in the pile's frame)."""
    seed = neighbour[1] if neighbour is not None and neighbour[1].verified else None
    direct = solve_cycle_in_frame(target, warm_start=warm_start, on_iteration=listener, seed=seed)
    if direct.verified or direct.stopped:
        return direct
    reasons = [f"direct starts: {direct.message}"]
    if neighbour is not None and neighbour[1].verified:
        seed_scenario, seed = PileFrame.of(neighbour[0]).scenario_in_frame(neighbour[0]), neighbour[1]
    else:
        seed_scenario = home_scenario(target)
        seed = solve_cycle_in_frame(seed_scenario, on_iteration=listener)
        if seed.stopped:
            seed.message = f"{'; '.join(reasons)}; the neighbour with the truck at the report's place: {seed.message}"
            return seed
        if not seed.verified:
            reasons.append(f"the neighbour with the truck at the report's place did not solve: {seed.message}")
            direct.message = "; ".join(reasons)
            return direct
    final, how = _continue(seed_scenario, seed, target, listener)
    if final is not None and final.stopped:
        final.message = f"{'; '.join(reasons)}; {final.message}"
        return final
    if final is not None:
        final.message = f"{final.message} by {how} (the direct starts failed: {direct.message})"
        final.rung = SolveRung.CONTINUATION
        return final
    reasons.append(how)
    direct.message = "; ".join(reasons)
    return direct


def _placed(solution: CycleSolution, frame: PileFrame, started_s: float) -> CycleSolution:
    solution.frame = frame
    solution.solve_time_s = time.perf_counter() - started_s
    return solution
