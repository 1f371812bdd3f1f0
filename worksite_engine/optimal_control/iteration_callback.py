"""IPOPT's per-iteration hook: progress reports and cancellation of a solve of :mod:`.problem`."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import casadi as ca

# Called after every IPOPT iteration with the iteration count; returning True asks IPOPT to stop.
IterationListener = Callable[[int], bool]


class IterationCallback(ca.Callback):  # type: ignore[misc]
    """IPOPT's per-iteration hook, forwarding the iteration count to whoever listens to this solve.

    CasADi fixes the callback when the solver is built, so one callback lives with the problem and
    the listener is swapped per solve; a non-zero return value makes IPOPT stop (User_Requested_Stop).
    """

    def __init__(self, variable_count: int, constraint_count: int, parameter_count: int) -> None:
        ca.Callback.__init__(self)
        self._sizes = {"x": variable_count, "lam_x": variable_count, "g": constraint_count}
        self._sizes.update(lam_g=constraint_count, p=parameter_count, lam_p=parameter_count, f=1)
        self.listener: IterationListener | None = None
        self.iteration = 0
        self.construct("iteration_callback", {})

    def get_n_in(self) -> int:
        return int(ca.nlpsol_n_out())

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return str(ca.nlpsol_out(i))

    def get_name_out(self, i: int) -> str:
        return "stop"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        size = self._sizes.get(str(ca.nlpsol_out(i)), 0)
        return ca.Sparsity.dense(size) if size else ca.Sparsity(0, 0)

    def eval(self, arguments: Sequence[ca.DM]) -> list[int]:
        listener = self.listener
        self.iteration += 1
        return [int(bool(listener(self.iteration)))] if listener is not None else [0]
