"""Poses a scenario or a plan gives, checked against the site's terrain before anything is stored.

A site in a projected CRS has coordinates in the hundreds of kilometres; a pose typed as a local
offset (the report's pile at (0, 0)) then lies far off the ground, and a solve there would "succeed"
on no terrain at all. A pose must lie within the terrain's extent: the rectangle its cells or points
span, as its upload summary gives it (decision #730). A face's toe must also be on surveyed ground;
the planner checks that where it places the face (:mod:`worksite_engine.scheduling.dig_faces`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from worksite_engine.errors import WorksiteInputError

# Poses this close outside the extent are on it: a pose typed to the millimetre on the survey's edge.
EDGE_SLACK_M = 1e-3


class OffTerrainError(WorksiteInputError):
    """A pose lies outside the site's terrain; ``field`` names the request field that holds it."""


@dataclass(frozen=True)
class NamedPose:
    """A pose of a request: what a site manager calls it, the field that holds it, and where it is (site m)."""

    label: str
    field: str
    x_m: float
    y_m: float


def extent_of_summary(summary: Mapping[str, Any]) -> tuple[float, float, float, float]:
    """``(min_x_m, min_y_m, max_x_m, max_y_m)`` of a terrain upload's stored summary."""
    return (
        float(summary["min_x_m"]),
        float(summary["min_y_m"]),
        float(summary["max_x_m"]),
        float(summary["max_y_m"]),
    )


def describe_extent(extent_m: tuple[float, float, float, float]) -> str:
    min_x, min_y, max_x, max_y = extent_m
    return f"x {min_x:.1f} to {max_x:.1f} m, y {min_y:.1f} to {max_y:.1f} m"


def check_poses_on_terrain(poses: Iterable[NamedPose], extent_m: tuple[float, float, float, float]) -> None:
    """Refuse the first pose outside ``extent_m`` with the pose, the terrain's extent and what to do."""
    min_x, min_y, max_x, max_y = extent_m
    for pose in poses:
        inside_x = min_x - EDGE_SLACK_M <= pose.x_m <= max_x + EDGE_SLACK_M
        inside_y = min_y - EDGE_SLACK_M <= pose.y_m <= max_y + EDGE_SLACK_M
        if not (inside_x and inside_y):
            raise OffTerrainError(
                f"{pose.label} ({pose.x_m:.1f}, {pose.y_m:.1f}) m is off the site's terrain, which covers "
                f"{describe_extent(extent_m)}: give it in the site's coordinates, on the terrain",
                field=pose.field,
            )
