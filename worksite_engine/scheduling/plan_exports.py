"""A plan's downloads: the cycle table (CSV), each vehicle's trajectory (CSV and JSON), the paths (GeoJSON).

A vehicle's trajectory strings its cycles' optimized trajectories together, in the vehicle's order,
each laid on its cycle's planned span: the samples come from the solved advance point nearest the
cycle's (``trajectory_key``), whose duration differs from the cycle's
interpolated time by a few per cent, so their times are scaled onto ``start_s .. end_s``. Time then only
runs forward: a sample at the instant the last one was written (a cycle's end, the next one's start) is
written once. ``cycle`` numbers the cycles in the vehicle's order.
GeoJSON coordinates are site metres, with the site's CRS named where it has one. Positions are float64
throughout and written in full in every one of these files (``trajectory_files.is_position``), so a site
in a projected CRS keeps its millimetres (docs/formats.md, "Positions").
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from api_schemas.plan_document import PlanDocument
from worksite_engine.trajectory_files import columns_csv, table_csv

CYCLE_TABLE_HEADER = (
    "vehicle_id",
    "order",
    "face_id",
    "dump_id",
    "start_s",
    "end_s",
    "dig_x_m",
    "dig_y_m",
    "dig_heading_rad",
    "dump_x_m",
    "dump_y_m",
    "dump_heading_rad",
    "tonnes",
    "cycle_time_s",
    "fuel_g",
    "cost",
    "trajectory_key",
)
# Signals a vehicle's trajectory file carries (the optimizer's full set is in each cycle's solution).
VEHICLE_SIGNALS = (
    "x_m",
    "y_m",
    "heading_rad",
    "speed_m_s",
    "engine_speed_rad_s",
    "steering_rad",
    "lift_cylinder_m",
    "fuel_rate_g_s",
)


def cycle_table_csv(document: PlanDocument) -> str:
    """One row per planned cycle: vehicle, order, face, dump, poses (in full), tonnes, time, fuel, cost (8 digits)."""
    rows = [
        (
            c.vehicle_id,
            str(c.order),
            c.face_id,
            c.dump_id,
            c.start_s,
            c.end_s,
            c.dig_pose.x_m,
            c.dig_pose.y_m,
            c.dig_pose.heading_rad,
            c.dump_pose.x_m,
            c.dump_pose.y_m,
            c.dump_pose.heading_rad,
            c.tonnes,
            c.cycle_time_s,
            c.fuel_g,
            c.cost,
            c.trajectory_key,
        )
        for c in document.cycles
    ]
    return table_csv(CYCLE_TABLE_HEADER, rows, number_format=".8g")


def vehicle_trajectory(
    document: PlanDocument, vehicle_id: str, solutions: Mapping[str, Mapping[str, Any]]
) -> dict[str, list[Any]]:
    """The vehicle's planned day as columns: ``t_s`` from the shift's start, ``cycle``, and the signals."""
    columns: dict[str, list[Any]] = {"t_s": [], "cycle": [], "stage": []}
    columns.update({name: [] for name in VEHICLE_SIGNALS})
    own = sorted((c for c in document.cycles if c.vehicle_id == vehicle_id), key=lambda c: c.order)
    for cycle in own:
        trajectory = solutions[cycle.trajectory_key].get("trajectory") or {}
        times_s = [float(t) for t in trajectory.get("t_s", [])]
        solved_s = times_s[-1] - times_s[0] if times_s else 0.0
        scale = (cycle.end_s - cycle.start_s) / solved_s if solved_s > 0.0 else 1.0
        for k, t_s in enumerate(times_s):
            at_s = cycle.start_s + (t_s - times_s[0]) * scale
            if columns["t_s"] and at_s <= columns["t_s"][-1]:
                continue
            columns["t_s"].append(at_s)
            columns["cycle"].append(cycle.order)
            columns["stage"].append(trajectory["stage"][k])
            for name in VEHICLE_SIGNALS:
                columns[name].append(trajectory[name][k])
    return columns


def vehicle_trajectory_csv(columns: Mapping[str, list[Any]]) -> str:
    return columns_csv(columns)


def paths_geojson(
    document: PlanDocument, solutions: Mapping[str, Mapping[str, Any]], crs: str | None = None
) -> dict[str, Any]:
    """Each planned cycle's path as a LineString in site metres, with its vehicle, order, face and dump."""
    features = []
    for cycle in document.cycles:
        trajectory = solutions[cycle.trajectory_key].get("trajectory") or {}
        coordinates = [
            [float(x), float(y)] for x, y in zip(trajectory.get("x_m", []), trajectory.get("y_m", []), strict=True)
        ]
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "LineString", "coordinates": coordinates},
                "properties": {
                    "vehicle_id": cycle.vehicle_id,
                    "order": cycle.order,
                    "face_id": cycle.face_id,
                    "dump_id": cycle.dump_id,
                    "start_s": cycle.start_s,
                    "tonnes": cycle.tonnes,
                },
            }
        )
    collection: dict[str, Any] = {"type": "FeatureCollection", "features": features}
    collection["crs"] = {"type": "name", "properties": {"name": crs or "site metres (local engineering grid)"}}
    return collection
