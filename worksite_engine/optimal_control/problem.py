"""Multi-stage optimal-control problem: direct collocation, solved by IPOPT.

Transcription. Each stage has N intervals with piecewise-constant controls and
its own free duration T, so its step is h = T / N. On each interval the state
is a polynomial of degree 3 through the interval's start node and three Radau
points, and the dynamics hold exactly at the Radau points; fuel is the Radau
quadrature of the fuel rate. Collocation is implicit, so the stiff
engine/converter mode (time constant ~50 ms at high engine speed, against
intervals of ~0.2 s) is stable, where explicit RK4 shooting went unstable (see
docs/model-decisions.md #18). Every collocation state is a bounded decision
variable, so the model is never evaluated outside its bounds (engine speed
stays positive where it divides). An equality constraint joins the last node
of each stage to the first node of the next, so states are continuous across
stages.

The objective and the constraints beyond bounds and dynamics are each stage's data
(:mod:`~worksite_engine.optimal_control.terms`): this module transcribes whatever terms a
stage lists and names no quantity of its own, except that it always integrates the model's
fuel rate, which every solve reports per stage.

Everything that changes from one scenario to the next (start state, pinned end
values, bounds, the problem's named parameters such as the costs' weights, each
stage's solve parameters) enters the NLP as bounds or parameters, so a problem is
built once per stage structure and re-solved without rebuilding, which is what
makes warm re-solves cheap.

Pure minimum-time/fuel problems with controls entering linearly have
bang-bang and singular arcs that slow IPOPT down; a small penalty on the
squared, scaled control increments (``control_smoothing``) regularizes them.
The reported cost excludes this term.

Decision variables are scaled by the model's typical magnitudes so IPOPT sees
numbers of order one.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from worksite_engine.optimal_control.compiled_solvers import cache_mode, cached_library, compile_library, nlp_key
from worksite_engine.optimal_control.ipopt_statuses import (
    CONVERGED_STATUSES,
    PLAIN_STATUS_MESSAGES,
    SAFETY_STOP_STATUSES,
    SAFETY_WALL_TIME_S,
)
from worksite_engine.optimal_control.iteration_callback import IterationCallback, IterationListener
from worksite_engine.optimal_control.radau import radau_interval_function
from worksite_engine.optimal_control.stage import Stage
from worksite_engine.optimal_control.terms import DurationCost, Holds, RunningCost, TerminalCost, weight_names

# A warm start that needs more iterations than this has lost its advantage over a cold start (about 90 for
# the six-stage cycle; warm re-solves take 15-55): it is stopped, and callers start cold instead.
WARM_MAX_ITERATIONS = 150
# IPOPT's bound pushes and first barrier parameter for a warm start from a converged solution.
WARM_PUSH, WARM_MU_INIT = 1e-8, 1e-8
# The return status of :meth:`MultiStageProblem.primal_start`'s point, which is not a solution.
PRIMAL_START = "primal start"
# The return status of :meth:`MultiStageProblem.primal_from`'s point: another scene's solution.
NEIGHBOUR_START = "neighbour start"
# IPOPT options for a start from another scene's solution (decision #851). Its dig may sit above this pile's
# surface, where the cut's gradient vanishes and the constraint Jacobian loses rank: IPOPT then raised the
# Hessian's regularization up to 3e19 on 210 of 244 iterations, refactorizing 20-odd times in each (0.1-0.36 s
# an iteration, 72 terrain faces' slowest solves). A constant regularization of the constraint block
# (``perturb_always_cd``, IPOPT's own remedy for degenerate constraints) kept them at 0.02-0.05 s. It is not
# used from the geometric guess, where it cost the report's cycle its first convergence (a restart, 15 s).
NEIGHBOUR_OPTIONS = {"ipopt.perturb_always_cd": "yes"}
# nlpsol options that take a derivative function, and the name each solver gives it ("nlp_" + name).
DERIVATIVES = (("grad_f", "grad_f"), ("jac_g", "jac_g"), ("hess_lag", "hess_l"))


@dataclass(frozen=True)
class SolverSettings:
    max_iterations: int = 500
    tolerance: float = 1e-6
    # A safety net per IPOPT call, never the budget that decides a result (SAFETY_WALL_TIME_S).
    max_wall_time_s: float = SAFETY_WALL_TIME_S
    # Weight of the squared scaled control increments added to the cost (module docstring).
    control_smoothing: float = 0.1
    # IPOPT's barrier update: "adaptive" took the six-stage cycle from 115 to 83 iterations.
    mu_strategy: str = "monotone"
    # Expand the NLP to scalar expressions: faster evaluations, slower construction.
    expand: bool = True


@dataclass
class StageValues:
    """Node states (N+1, nx), interval controls (N, nu) and duration of one stage."""

    states: np.ndarray
    controls: np.ndarray
    duration_s: float
    fuel_g: float = math.nan
    parameters: dict[str, float] = field(default_factory=dict)  # the stage's solve parameters
    # The problem's parameters this stage's model could take (a stage's fixed values still win over them).
    supplied: dict[str, float] = field(default_factory=dict)

    @property
    def given(self) -> dict[str, float]:
        """Every value this stage was solved with besides its fixed ones, for
        :meth:`~worksite_engine.optimal_control.stage.Stage.parameter_vector`."""
        return {**self.supplied, **self.parameters}


@dataclass
class RawSolve:
    """What one IPOPT call returned, before it is judged and named."""

    converged: bool
    return_status: str
    message: str
    iterations: int
    solve_time_s: float
    cost: float
    stages: list[StageValues]
    primal: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    # Each objective term's weighted value, by the term's name (they sum to ``cost``).
    cost_terms: dict[str, float] = field(default_factory=dict)

    @property
    def safety_stopped(self) -> bool:
        """The wall-clock safety net stopped this call: its outcome says how busy the machine was, nothing more."""
        return self.return_status in SAFETY_STOP_STATUSES


@dataclass
class _StageLayout:
    states: np.ndarray  # (N+1, nx) indices into the decision vector
    inner_states: np.ndarray  # (N*d, nx) collocation-point states
    controls: np.ndarray  # (N, nu)
    duration: int


def _named_vector(
    stage: Stage, supplied: Mapping[str, ca.MX], vectors: dict[tuple[str, ...], ca.MX], names: tuple[str, ...]
) -> ca.MX:
    """The vector of ``names``' values in ``stage``: fixed by it, or from the NLP's parameters (``supplied``);
    built once per stage and list of names (``vectors``), so the model's own vector is shared by its uses."""
    if names not in vectors:
        unknown = [k for k in names if k not in stage.model_parameters and k not in supplied]
        if unknown:
            raise ValueError(f"stage {stage.name}: {unknown} are neither fixed, given per stage nor shared")
        vectors[names] = ca.vertcat(
            *[stage.model_parameters[k] if k in stage.model_parameters else supplied[k] for k in names]
        )
    return vectors[names]


# A stage's end value for a pinned state: exact, or an interval (low, high).
EndValue = float | tuple[float, float]


@dataclass
class MultiStageProblem:
    """A built NLP for a list of stages; solve it with :meth:`solve`."""

    stages: Sequence[Stage]
    collocation_degree: int = 3
    settings: SolverSettings = field(default_factory=SolverSettings)
    construction_time_s: float = 0.0
    # What every solve's ``parameters`` gives, in the NLP parameter vector's order: the model parameters
    # the stages take from the solve rather than fix (a payload; a pile's shape, so that one built problem
    # serves every pile of a structure) and the costs' weights (any left out follow, see parameter_names).
    shared_parameters: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        started = time.perf_counter()
        self._build()
        self.construction_time_s = time.perf_counter() - started

    # -- construction -------------------------------------------------------
    def _check_parameters(self, stage: Stage) -> None:
        """Every model parameter the stage does not fix comes from the solve, by name."""
        given = set(self.parameter_names) | set(stage.solve_parameters)
        missing = [n for n in stage.model.parameter_names if n not in stage.model_parameters and n not in given]
        if missing:
            raise ValueError(
                f"stage {stage.name}: model parameters {missing} are neither fixed, given per stage nor shared"
            )

    def _build(self) -> None:
        global_p = ca.MX.sym("problem_p", len(self.parameter_names))
        param = dict(zip(self.parameter_names, ca.vertsplit(global_p), strict=True))
        # Each stage's solve parameters follow the problem's own in the NLP's parameter vector.
        stage_symbols = [
            {name: ca.MX.sym(f"{stage.name}_{name}") for name in stage.solve_parameters} for stage in self.stages
        ]
        problem_p = ca.vertcat(global_p, *[symbol for symbols in stage_symbols for symbol in symbols.values()])
        self._parameter_count = int(problem_p.numel())
        variables: list[ca.MX] = []
        scales: list[np.ndarray] = []
        constraints: list[ca.MX] = []
        self._layouts = []
        stage_fuel: list[ca.MX] = []
        increments: list[ca.MX] = []
        inequalities: list[ca.MX] = []  # path constraints, h <= 0, after every equality in g
        # The objective's terms by name: the first stage's term (its weight and kind) and every stage's part.
        terms: dict[str, tuple[DurationCost | RunningCost | TerminalCost, list[ca.MX]]] = {}
        offset = 0
        previous_last_node: ca.MX | None = None
        d = self.collocation_degree

        def new_block(name: str, rows: int, cols: int, scale: Sequence[float]) -> tuple[ca.MX, np.ndarray]:
            nonlocal offset
            symbol = ca.MX.sym(name, rows, cols)
            variables.append(ca.vec(symbol))
            scales.append(np.tile(np.asarray(scale, dtype=float), cols))
            # Column-major: element (i, j) of the block sits at offset + j*rows + i.
            index = offset + np.arange(rows * cols).reshape(cols, rows)
            offset += rows * cols
            return symbol * ca.repmat(ca.DM(scale), 1, cols), index

        interval_functions: dict[tuple[int, ...], ca.Function] = {}
        for stage, symbols in zip(self.stages, stage_symbols, strict=True):
            self._check_parameters(stage)
            model = stage.model
            n, nx = stage.intervals, model.state_count
            integrands = [model.fuel_rate_g_s]
            for cost in stage.costs:
                if isinstance(cost, RunningCost) and all(cost.integrand is not f for f in integrands):
                    integrands.append(cost.integrand)
            # Stages sharing a model and integrands share their collocation function (parameters differ).
            key = (id(model), *(id(f) for f in integrands))
            if key not in interval_functions:
                interval_functions[key] = radau_interval_function(model, integrands, self.collocation_degree)
            interval = interval_functions[key].map(n)
            supplied = {**param, **symbols}  # what the NLP's parameter vector gives this stage
            vectors: dict[tuple[str, ...], ca.MX] = {}
            model_p = _named_vector(stage, supplied, vectors, model.parameter_names)
            states, state_index = new_block(f"{stage.name}_X", nx, n + 1, model.state_scale)
            inner, inner_index = new_block(f"{stage.name}_Xc", nx, n * d, model.state_scale)
            controls, control_index = new_block(f"{stage.name}_U", model.control_count, n, model.control_scale)
            duration, duration_index = new_block(f"{stage.name}_T", 1, 1, (1.0,))
            residuals, x_end, integrals = interval(
                states[:, :n], inner, controls, ca.repmat(model_p, 1, n), duration / n
            )
            path_functions = [model.path_constraints] if model.path_constraints is not None else []
            path_functions += [constraint.function for constraint in stage.path_constraints]
            for function in path_functions:
                limits = function.map(n)(states[:, :n], controls, ca.repmat(model_p, 1, n))
                inequalities.append(ca.vec(limits))
            constraints.append(ca.vec(residuals))
            constraints.append(ca.vec((x_end - states[:, 1:]) / ca.repmat(ca.DM(model.state_scale), 1, n)))
            if previous_last_node is not None:
                constraints.append((states[:, 0] - previous_last_node) / ca.DM(model.state_scale))
            previous_last_node = states[:, n]
            for end in stage.end_constraints:
                residual = ca.vec(end.function(states[:, n], _named_vector(stage, supplied, vectors, end.parameters)))
                (constraints if end.holds is Holds.EQUAL_ZERO else inequalities).append(residual)
            self._layouts.append(_StageLayout(state_index, inner_index, control_index, int(duration_index[0, 0])))
            totals = ca.sum2(integrals)
            by_integrand = [totals] if len(integrands) == 1 else ca.vertsplit(totals)
            stage_fuel.append(by_integrand[0])
            for cost in stage.costs:
                if isinstance(cost, DurationCost):
                    part = duration
                elif isinstance(cost, RunningCost):
                    part = by_integrand[next(i for i, f in enumerate(integrands) if f is cost.integrand)]
                else:
                    part = cost.function(states[:, n], _named_vector(stage, supplied, vectors, cost.parameters))
                first, parts = terms.setdefault(cost.name, (cost, []))
                if type(first) is not type(cost) or first.weight != cost.weight:
                    raise ValueError(f"cost {cost.name!r}: stage {stage.name} weights or measures it otherwise")
                parts.append(part)
            # Scaled control increments, for the smoothness regularization (see module docstring).
            increments.append(ca.vec(ca.diff(controls, 1, 1) / ca.repmat(ca.DM(model.control_scale), 1, n - 1)))

        weighted = {name: param[term.weight] * ca.sum1(ca.vertcat(*parts)) for name, (term, parts) in terms.items()}
        values = list(weighted.values())
        objective = values[0] if values else ca.MX(0.0)
        for value in values[1:]:
            objective = objective + value
        fuel_by_stage = ca.vertcat(*stage_fuel)
        self._term_names = tuple(weighted)
        regularization = self.settings.control_smoothing * ca.sumsqr(ca.vertcat(*increments))
        w_hat = ca.vertcat(*variables)
        self._equality_count = int(ca.vertcat(*constraints).numel())
        g = ca.vertcat(*constraints, *inequalities)
        self._scale = np.concatenate(scales)
        self._constraint_count = int(g.numel())
        self._nlp: dict[str, Any] = {"x": w_hat, "p": problem_p, "f": objective + regularization, "g": g}
        self._report = ca.Function("report", [w_hat, problem_p], [objective, fuel_by_stage, ca.vertcat(*values)])
        self._solver_options: dict[str, Any] = {
            "ipopt.print_level": 0,
            "print_time": False,
            "expand": self.settings.expand,
            "ipopt.sb": "yes",
            "ipopt.max_iter": self.settings.max_iterations,
            "ipopt.tol": self.settings.tolerance,
            "ipopt.max_wall_time": self.settings.max_wall_time_s,
            "ipopt.mu_strategy": self.settings.mu_strategy,
        }
        self._solvers: dict[tuple[str, bool], ca.Function] = {}
        self._iteration_callback: IterationCallback | None = None
        # A library compiled by an earlier process replaces the expansion and derivative generation.
        mode = cache_mode()
        self._key = nlp_key(self._nlp) if mode != "off" else ""
        self._library = cached_library(self._key) if self._key else None
        self._solver("cold", listened=False)  # the plain cold solver is always needed: build it now
        if self._library is None and mode == "compile":
            self._library = compile_library(self._key, self._solvers[("cold", False)])

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """What :meth:`solve`'s ``parameters`` must give: the shared parameters, then any weight of the stages'
        costs they leave out."""
        weights = weight_names([cost for stage in self.stages for cost in stage.costs])
        return self.shared_parameters + tuple(w for w in weights if w not in self.shared_parameters)

    @property
    def compiled(self) -> bool:
        """Whether IPOPT evaluates this problem through a compiled library from the solver cache."""
        return self._library is not None

    def _solver(self, start: str, listened: bool) -> ca.Function:
        """The NLP solver, built on first use. ``start``: "cold"; "warm", IPOPT trusts the given primal
        and dual point of a previous solution and has WARM_MAX_ITERATIONS; "primal", the same trust in
        a primal point alone (:meth:`primal_start`), with the full iteration budget; "neighbour", a primal
        start from another scene's solution (:meth:`primal_from`), with NEIGHBOUR_OPTIONS; "rescue", a warm start
        from an unconverged iterate with the monotone barrier update (:meth:`solve`'s ``rescue``). ``listened``
        attaches the per-iteration callback (progress reports, cancellation)."""
        key = (start, listened)
        if key not in self._solvers:
            options = dict(self._solver_options)
            if start != "cold":
                # A warm start from a solution (its duals too) trusts it closely: on the cycle's re-solves
                # (pile moved 0.3 m, +10 % payload) a barrier of 1e-8 took 5-7 iterations where 1e-4 took
                # 25-39, to the same cost. A primal point alone, or a failed iterate, is trusted less.
                push, barrier = (WARM_PUSH, WARM_MU_INIT) if start == "warm" else (1e-6, 1e-4)
                options.update(
                    {
                        "ipopt.warm_start_init_point": "yes",
                        "ipopt.warm_start_bound_push": push,
                        "ipopt.warm_start_mult_bound_push": push,
                        "ipopt.warm_start_bound_frac": push,
                        "ipopt.warm_start_slack_bound_push": push,
                        "ipopt.warm_start_slack_bound_frac": push,
                        "ipopt.mu_init": barrier,
                    }
                )
            if start == "neighbour":
                options.update(NEIGHBOUR_OPTIONS)
            if start in ("warm", "rescue"):
                options["ipopt.max_iter"] = min(self.settings.max_iterations, WARM_MAX_ITERATIONS)
            if start == "rescue":
                options["ipopt.mu_strategy"] = "monotone"
            if listened:
                if self._iteration_callback is None:
                    self._iteration_callback = IterationCallback(
                        self._scale.size, self._constraint_count, self._parameter_count
                    )
                options["iteration_callback"] = self._iteration_callback
            if self._library is not None:
                options.pop("expand")
                options["calc_lam_p"] = False  # the library holds no parameter gradient
                name = f"multistage_{start}{'_listened' if listened else ''}"
                self._solvers[key] = ca.nlpsol(name, "ipopt", str(self._library), options)
                return self._solvers[key]
            if self._solvers:
                # The NLP's derivatives are the same whatever IPOPT is told: reuse the first solver's
                # instead of generating them again (about three quarters of a solver's construction).
                first = next(iter(self._solvers.values()))
                options.update({option: first.get_function(f"nlp_{function}") for option, function in DERIVATIVES})
            name = f"multistage_{start}{'_listened' if listened else ''}"
            self._solvers[key] = ca.nlpsol(name, "ipopt", self._nlp, options)
        return self._solvers[key]

    # -- solving ------------------------------------------------------------
    def _bounds(
        self,
        start_state: Mapping[str, float],
        end_values: Sequence[Mapping[str, EndValue]],
        stages: Sequence[Stage] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        lower = np.full(self._scale.size, -np.inf)
        upper = np.full(self._scale.size, np.inf)
        for stage, layout, pins in zip(stages or self.stages, self._layouts, end_values, strict=True):
            model = stage.model
            for i, name in enumerate(model.state_names):
                lower[layout.states[:, i]], upper[layout.states[:, i]] = stage.state_interval(name)
                lower[layout.inner_states[:, i]], upper[layout.inner_states[:, i]] = stage.state_interval(name)
            for i, name in enumerate(model.control_names):
                lower[layout.controls[:, i]], upper[layout.controls[:, i]] = stage.control_interval(name)
            lower[layout.duration], upper[layout.duration] = stage.duration_bounds_s
            for name in stage.end_pinned_states:
                index = layout.states[-1, model.index(name)]
                pin = pins[name]
                lower[index], upper[index] = pin if isinstance(pin, tuple) else (pin, pin)
        first = self.stages[0].model
        for i, name in enumerate(first.state_names):
            index = self._layouts[0].states[0, i]
            lower[index] = upper[index] = start_state[name]
        return lower / self._scale, upper / self._scale

    def _primal(self, guess: Sequence[StageValues]) -> np.ndarray:
        primal = np.zeros(self._scale.size)
        for layout, values in zip(self._layouts, guess, strict=True):
            primal[layout.states] = values.states
            # Collocation points start on the straight line between their interval's nodes.
            tau = np.asarray(ca.collocation_points(self.collocation_degree, "radau"))
            start, end = values.states[:-1], values.states[1:]
            inner = start[:, None, :] + tau[None, :, None] * (end - start)[:, None, :]
            primal[layout.inner_states] = inner.reshape(-1, values.states.shape[1])
            primal[layout.controls] = values.controls
            primal[layout.duration] = values.duration_s
        return primal / self._scale

    def primal_start(
        self,
        start_state: Mapping[str, float],
        end_values: Sequence[Mapping[str, EndValue]],
        guess: Sequence[StageValues],
        stages: Sequence[Stage] | None = None,
    ) -> RawSolve:
        """A warm start from a primal point alone (multipliers zero), e.g. separately solved phases: IPOPT
        then starts near the point rather than pushing it into the interior as a cold start does."""
        lower, upper = self._bounds(start_state, end_values, stages)
        primal = np.clip(self._primal(guess), lower, upper)
        return RawSolve(
            converged=False,
            return_status=PRIMAL_START,
            message="a primal starting point",
            iterations=0,
            solve_time_s=0.0,
            cost=math.nan,
            stages=list(guess),
            primal=primal,
            lam_x=np.zeros_like(primal),
            lam_g=np.zeros(self._constraint_count),
        )

    def primal_from(self, raw: RawSolve) -> RawSolve | None:
        """Another scene's solution of this problem's layout as a primal start (its point, no multipliers), or
        None if its layout differs. A full warm start (multipliers too, barrier 1e-8) trusts a point closely;
        from a different face or dump it spent 150 iterations at 0.15 s each before failing, where a primal
        start from the same point took 37-61 iterations at 0.03 s (the planning benchmark's faces)."""
        if raw.primal.size != self._scale.size:
            return None
        return dataclasses.replace(
            raw,
            converged=False,
            return_status=NEIGHBOUR_START,
            message="a solved neighbour's point",
            lam_x=np.zeros_like(raw.primal),
            lam_g=np.zeros(self._constraint_count),
        )

    def solve(
        self,
        start_state: Mapping[str, float],
        end_values: Sequence[Mapping[str, EndValue]],
        parameters: Mapping[str, float],
        initial_guess: Sequence[StageValues],
        warm_start: RawSolve | None = None,
        on_iteration: IterationListener | None = None,
        bounds_from: Sequence[Stage] | None = None,
        stage_parameters: Sequence[Mapping[str, float]] | None = None,
        rescue: bool = False,
    ) -> RawSolve:
        """Solve for one scenario. ``warm_start`` reuses a previous solution's primal and duals;
        ``on_iteration`` hears each IPOPT iteration and may stop the solve by returning True.
        ``bounds_from`` replaces the built stages' bounds (same models, meshes and pins: only the
        bounds differ, e.g. a site's limits), so a built problem serves scenarios that differ in them.
        ``parameters`` gives every name of :attr:`parameter_names`; ``stage_parameters`` each stage's solve
        parameters (none needed for stages without any).
        ``rescue`` restarts from ``warm_start``, an iterate that did not converge, with IPOPT's monotone
        barrier update: near a degenerate optimum the adaptive update can cycle between two points for
        hundreds of iterations (the dual infeasibility stuck at 1e-3), where the monotone one converges in
        about a dozen (issue 14's diagnosis)."""
        lower, upper = self._bounds(start_state, end_values, bounds_from)
        given = stage_parameters or [{} for _ in self.stages]
        solved = [stage.solved_values(values) for stage, values in zip(self.stages, given, strict=True)]
        missing = [name for name in self.parameter_names if name not in parameters]
        if missing:
            raise ValueError(f"the solve needs parameters {missing}")
        p = np.array(
            [parameters[name] for name in self.parameter_names]
            + [value for values in solved for value in values.values()],
            dtype=float,
        )
        zeros = np.zeros(self._constraint_count)
        below = zeros.copy()
        below[self._equality_count :] = -np.inf
        arguments = {"lbx": lower, "ubx": upper, "lbg": below, "ubg": zeros, "p": p}
        starts = {PRIMAL_START: "primal", NEIGHBOUR_START: "neighbour"}
        start = "cold" if warm_start is None else starts.get(warm_start.return_status, "warm")
        if rescue and warm_start is not None:
            start = "rescue"
        solver = self._solver(start, listened=on_iteration is not None)
        if warm_start is not None:
            arguments.update(x0=warm_start.primal, lam_x0=warm_start.lam_x, lam_g0=warm_start.lam_g)
        else:
            arguments["x0"] = np.clip(self._primal(initial_guess), lower, upper)
        started = time.perf_counter()
        if on_iteration is not None:
            assert self._iteration_callback is not None
            self._iteration_callback.listener, self._iteration_callback.iteration = on_iteration, 0
        try:
            result = solver(**arguments)
        finally:
            if self._iteration_callback is not None:
                self._iteration_callback.listener = None
        solve_time_s = time.perf_counter() - started
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        primal = np.array(result["x"]).ravel()
        physical = primal * self._scale
        cost, stage_fuel, term_values = self._report(primal, p)
        stage_fuel = np.array(stage_fuel).ravel()
        supplied = {name: float(parameters[name]) for name in self.parameter_names}
        stages = [
            StageValues(
                states=physical[layout.states],
                controls=physical[layout.controls],
                duration_s=float(physical[layout.duration]),
                fuel_g=float(stage_fuel[k]),
                parameters=solved[k],
                supplied={name: v for name, v in supplied.items() if name in stage.model.parameter_names},
            )
            for k, (stage, layout) in enumerate(zip(self.stages, self._layouts, strict=True))
        ]
        converged = bool(stats.get("success", False)) and status in CONVERGED_STATUSES
        return RawSolve(
            converged=converged,
            return_status=status,
            message=PLAIN_STATUS_MESSAGES.get(status, f"the optimizer stopped with status {status}"),
            iterations=int(stats.get("iter_count", 0)),
            solve_time_s=solve_time_s,
            cost=float(cost),
            stages=stages,
            primal=primal,
            lam_x=np.array(result["lam_x"]).ravel(),
            lam_g=np.array(result["lam_g"]).ravel(),
            cost_terms=dict(zip(self._term_names, np.array(term_values, dtype=float).ravel().tolist(), strict=True)),
        )
