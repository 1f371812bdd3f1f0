"""From a site and a plan request to priced candidate cycles: regions, faces, dump points, solves.

The steps, each a function so the service can report progress between them:

1. :func:`prepare_site`: cut/fill, cut regions, the faces (placed or proposed) with their soil class,
   and the dump points;
2. :func:`candidate_specs`: every (face, dump point, machine model) pairing a goal can use, at each
   face-advance point;
3. (the caller solves their scenarios, :mod:`.cycle_costs`);
4. :func:`advance_tables`: each candidate's time and fuel along its face's advance
   (:class:`.advance_table.AdvanceTable`), interpolated linearly between the solved points, and
   checked against direct solves half-way between them.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from api_schemas.plan_request import PlanRequest
from worksite_engine.scheduling.advance_table import AdvanceTable
from worksite_engine.scheduling.candidate_scenarios import CandidateSpec
from worksite_engine.scheduling.cycle_costs import CycleCost
from worksite_engine.scheduling.dig_faces import FaceGeometry, place_face, propose_face
from worksite_engine.scheduling.instance import DigFace, DumpPoint, PlanInputError, Pose
from worksite_engine.site.cut_fill import CutFillGrid, EarthworkRegion, compute_cut_fill, connected_regions
from worksite_engine.site.earthwork_volumes import soil_class_codes_on
from worksite_engine.site.material_map import MaterialMap
from worksite_engine.site.soil_classes import SOIL_CLASS_IDS
from worksite_engine.site.surface_sampling import CellGrid, surface_extent_m
from worksite_engine.site.terrain_extent import NamedPose, check_poses_on_terrain
from worksite_engine.site.terrain_surface import TerrainSurface
from worksite_engine.soil.materials import load_material
from worksite_engine.vehicle.params import require_known_machine

# Cut regions smaller than this are grading touch-ups, not loader work: 20 m^2 is about two loader
# footprints (a mid-size loader is 8 m x 2.9 m).
MIN_REGION_AREA_M2 = 20.0


@dataclass(frozen=True)
class PreparedSite:
    """The site as the scheduler sees it: its cut/fill, regions, faces (with soil) and dump points."""

    cut_fill: CutFillGrid
    regions: tuple[EarthworkRegion, ...]
    faces: tuple[FaceGeometry, ...]
    dig_faces: tuple[DigFace, ...]  # the same faces with material and the volume each may take
    dumps: tuple[DumpPoint, ...]
    materials: MaterialMap | None


def prepare_site(
    request: PlanRequest, terrain: TerrainSurface, design: TerrainSurface, materials: MaterialMap | None
) -> PreparedSite:
    """Cut/fill, regions, faces and dump points; refuses a request its site cannot carry, with a sentence."""
    for index, entry in enumerate(request.fleet):  # an unknown model is refused here, naming the known ones
        require_known_machine(entry.machine_model, field=f"fleet.{index}.machine_model")
    check_poses_on_terrain(plan_poses(request), surface_extent_m(terrain))
    options = request.options
    cut_fill = compute_cut_fill(terrain, design, cell_size_m=options.cell_size_m, tolerance_m=options.tolerance_m)
    regions = tuple(r for r in connected_regions(cut_fill, min_area_m2=MIN_REGION_AREA_M2) if r.kind == "cut")
    dumps = tuple(
        DumpPoint(
            dump_id=d.dump_id,
            pose=Pose(d.x_m, d.y_m, d.heading_rad),
            kind=d.kind,
            capacity_bank_m3=d.capacity_bank_m3,
            truck_count=d.truck_count,
            haul_rate_t_per_h=d.haul_rate_t_per_h,
            truck_payload_kg=d.truck_payload_kg,
        )
        for d in request.dumps
    )
    by_id = {r.region_id: r for r in regions}
    for goal in request.goals:
        if goal.region_id not in by_id:
            known = ", ".join(f"{r.region_id} ({r.volume_m3:,.0f} m3)" for r in regions) or "none"
            raise PlanInputError(
                f"goal {goal.goal_id} takes from cut region {goal.region_id}, which the cut/fill does not have; "
                f"its cut regions are {known}"
            )
    faces = _faces(request, cut_fill, regions, dumps)
    # Faces sharing a region share its width and its volume: each retreats over its part of the front.
    sharing = Counter(f.region_id for f in faces)
    faces = tuple(replace(f, width_m=f.width_m / sharing[f.region_id]) for f in faces)
    codes = soil_class_codes_on(cut_fill.grid, materials)
    dig_faces = tuple(
        _dig_face(request, face, by_id[face.region_id], codes, cut_fill.grid, sharing[face.region_id]) for face in faces
    )
    _check_goals_fit_regions(request, regions, dig_faces)
    return PreparedSite(cut_fill, regions, faces, dig_faces, dumps, materials)


def plan_poses(request: PlanRequest) -> list[NamedPose]:
    """Every pose a plan request puts on the site: its faces' toes, its dump points, its machines' starts."""
    poses = [NamedPose(f"face {f.face_id}'s toe", f"faces.{i}", f.x_m, f.y_m) for i, f in enumerate(request.faces)]
    for i, d in enumerate(request.dumps):
        kind = "truck stand" if d.kind == "truck" else "fill zone"
        poses.append(NamedPose(f"{kind} {d.dump_id}", f"dumps.{i}", d.x_m, d.y_m))
    for i, entry in enumerate(request.fleet):
        if entry.start_x_m is not None and entry.start_y_m is not None:
            label = f"the start of the {entry.machine_model} machines"
            poses.append(NamedPose(label, f"fleet.{i}", entry.start_x_m, entry.start_y_m))
    return poses


def _check_goals_fit_regions(
    request: PlanRequest, regions: tuple[EarthworkRegion, ...], dig_faces: tuple[DigFace, ...]
) -> None:
    """A goal larger than the material its region holds is refused: no plan could meet it."""
    for region in regions:
        asked_t = sum(g.tonnes for g in request.goals if g.region_id == region.region_id)
        faces = [f for f in dig_faces if f.region_id == region.region_id]
        if not faces or asked_t == 0.0:
            continue
        held_t = region.volume_m3 * faces[0].bank_density_kg_m3 / 1000.0
        if asked_t > held_t:
            raise PlanInputError(
                f"cut region {region.region_id} holds {region.volume_m3:,.0f} m3 bank ({held_t:,.0f} t of "
                f"{faces[0].material_id}); the goals ask {asked_t:,.0f} t from it: lower the goal, or take the rest "
                "from another region"
            )


def _faces(
    request: PlanRequest, cut_fill: CutFillGrid, regions: tuple[EarthworkRegion, ...], dumps: tuple[DumpPoint, ...]
) -> tuple[FaceGeometry, ...]:
    by_id = {r.region_id: r for r in regions}
    if not request.faces:
        wanted = [g.region_id for g in request.goals]
        out = []
        for region_id in dict.fromkeys(wanted):
            region_dumps = [
                d for d in dumps if any(d.dump_id in g.dump_ids for g in request.goals if g.region_id == region_id)
            ]
            out.append(propose_face(cut_fill, by_id[region_id], f"{region_id}-face", region_dumps))
        return tuple(out)
    out = []
    for index, placement in enumerate(request.faces):
        region = (
            by_id.get(placement.region_id) if placement.region_id else _nearest(regions, placement.x_m, placement.y_m)
        )
        if region is None:
            raise PlanInputError(
                f"face {placement.face_id} names cut region {placement.region_id}, which does not exist",
                field=f"faces.{index}.region_id",
            )
        field = f"faces.{index}"
        out.append(
            place_face(cut_fill, region, placement.face_id, placement.x_m, placement.y_m, placement.heading_rad, field)
        )
    return tuple(out)


def _nearest(regions: tuple[EarthworkRegion, ...], x_m: float, y_m: float) -> EarthworkRegion | None:
    if not regions:
        return None
    return min(regions, key=lambda r: math.hypot(r.centroid_m[0] - x_m, r.centroid_m[1] - y_m))


def _dig_face(
    request: PlanRequest, face: FaceGeometry, region: EarthworkRegion, codes: np.ndarray, grid: CellGrid, sharing: int
) -> DigFace:
    material_id = _soil_at(codes, grid, face.toe) or request.options.default_material
    moisture = request.weather.moisture_by_class.get(material_id, request.weather.moisture)
    soil = load_material(material_id, moisture)
    return DigFace(
        face_id=face.face_id,
        region_id=face.region_id,
        toe=face.toe,
        material_id=material_id,
        moisture=moisture,
        bank_volume_m3=region.volume_m3 / sharing,  # the faces of one region share its volume equally
        bank_density_kg_m3=soil.bank_density_kg_m3,
    )


def _soil_at(codes: np.ndarray, grid: CellGrid, pose: Pose) -> str | None:
    col = int((pose.x_m - grid.x0_m) // grid.cell_size_m)
    row = grid.row_count - 1 - int((pose.y_m - grid.y0_m) // grid.cell_size_m)
    if 0 <= row < grid.row_count and 0 <= col < grid.column_count and codes[row, col] >= 0:
        return SOIL_CLASS_IDS[int(codes[row, col])]
    return None


def candidate_specs(request: PlanRequest, prepared: PreparedSite) -> list[CandidateSpec]:
    """Each (face, dump point, machine model) a goal can use, at ``advance_points`` points of the face's advance."""
    models = list(dict.fromkeys(entry.machine_model for entry in request.fleet))
    specs = []
    for face, dig in zip(prepared.faces, prepared.dig_faces, strict=True):
        dump_ids = {d for g in request.goals if g.region_id == face.region_id for d in g.dump_ids}
        for dump in prepared.dumps:
            if dump.dump_id not in dump_ids:
                continue
            for model in models:
                for removed in advance_volumes_m3(dig.bank_volume_m3, request.options.advance_points):
                    specs.append(
                        CandidateSpec(
                            face, dump, model, dig.material_id, dig.moisture, removed, request.weather.moisture
                        )
                    )
    return specs


def advance_volumes_m3(bank_volume_m3: float, points: int) -> list[float]:
    """Removed volumes at which a face's cycles are solved: evenly from untouched to dug out."""
    return [float(v) for v in np.linspace(0.0, bank_volume_m3, points)]


def advance_tables(
    specs: list[CandidateSpec], costs_by_spec: Mapping[int, CycleCost]
) -> tuple[dict[str, AdvanceTable], dict[str, str]]:
    """Per candidate id, its table over the points that verified; and, per candidate left out, why.

    A candidate is left out when its untouched face (the first point) failed: it cannot start.
    """
    grouped: dict[str, list[tuple[float, CycleCost]]] = {}
    for index, spec in enumerate(specs):
        grouped.setdefault(spec.candidate_id, []).append((spec.removed_bank_m3, costs_by_spec[index]))
    tables, left_out = {}, {}
    for candidate_id, points in grouped.items():
        points.sort(key=lambda p: p[0])
        good = [(v, c) for v, c in points if c.ok and c.cycle_time_s is not None and c.fuel_g is not None]
        if not good or good[0][0] > 0.0:
            left_out[candidate_id] = points[0][1].message
            continue
        tables[candidate_id] = AdvanceTable(
            tuple(v for v, _ in good),
            tuple(float(c.cycle_time_s or 0.0) for _, c in good),
            tuple(float(c.fuel_g or 0.0) for _, c in good),
        )
    return tables, left_out
