"""The engine's error hierarchy.

Every error a user can cause derives from :class:`WorksiteInputError`; the CLI
turns it into a non-zero exit with its message, and the web service into an
HTTP 4xx with its message. Messages are written for a site manager: they say
what is wrong and what to change, never only a traceback.
"""

from __future__ import annotations


class WorksiteError(Exception):
    """Base of every error raised on purpose by the engine."""


class WorksiteInputError(WorksiteError):
    """The input (a scenario, a machine-model file, an upload) is not usable.

    ``field`` is the request field a site manager changes to fix it (``machine``, ``faces.0``), when there
    is one; the service returns it beside the sentence, and a form shows the sentence there.
    """

    def __init__(self, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.field = field


class MachineModelError(WorksiteInputError):
    """A machine-model parameter file is missing, malformed or non-physical."""


class UnknownMachineError(WorksiteInputError):
    """A scenario names a machine model that has no parameter file (``field``: ``fleet.0.machine_model``...)."""


class ScenarioError(WorksiteInputError):
    """A scenario is valid JSON of the right shape but cannot be planned as given."""


class SolverTimeoutError(WorksiteError):
    """The optimizer was stopped by its wall-clock safety net on a solve the request needs.

    The machine's load decided it, not the input: the CLI exits 1 (the solver failed, not 2), a job
    fails with this sentence, and nothing of the stopped solve is stored, so a later run solves it.
    """
