"""Evaluation scenario files (``"kind": "evaluation"``): the baseline scene and the optimizer's weights."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal

from pydantic import ValidationError

from api_schemas.common import FiniteFloat, NonNegativeFloat, StrictModel
from api_schemas.cycle_scenario import CycleWeights
from api_schemas.scenario import ScenarioFileError, Weights, describe_validation_error


class EvaluationScene(StrictModel):
    """The report's scene (sec. 4.2.2): pile at (0, 0), truck at (14, -4), 1500 kg, 3.93 m dump height."""

    pile_x_m: FiniteFloat = 0.0
    pile_y_m: FiniteFloat = 0.0
    truck_x_m: FiniteFloat = 14.0
    truck_y_m: FiniteFloat = -4.0
    payload_kg: NonNegativeFloat = 1500.0
    dump_pin_height_m: NonNegativeFloat = 3.93


class EvaluationScenario(StrictModel):
    kind: Literal["evaluation"]
    name: str = "evaluation"
    machine: str = "reference-midsize"
    scene: EvaluationScene = EvaluationScene()
    # Time weight 3 per s against 1 per g: on this scene, the point of the trade-off curve whose
    # replay on the full-order model saves the most fuel while finishing well inside the baseline's time.
    weights: Weights = Weights(time=3.0, fuel=1.0)
    # `worksite evaluate-cycle`: the whole cycle's weights, as in cycle scenarios (eq. 118; the report's).
    cycle_weights: CycleWeights = CycleWeights()


def load_evaluation_file(path: Path) -> EvaluationScenario:
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ScenarioFileError(f"cannot read scenario file {path}: {exc.strerror}") from exc
    except json.JSONDecodeError as exc:
        raise ScenarioFileError(
            f"{path} is not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}"
        ) from exc
    try:
        return EvaluationScenario.model_validate(document)
    except ValidationError as exc:
        raise ScenarioFileError(
            f"{path} is not a valid evaluation scenario:\n{describe_validation_error(exc)}"
        ) from exc
