"""Terrain meshes: STL, OBJ, PLY and GLB, read with trimesh.

The mesh is taken as a TIN with z up (x = easting, y = northing) in
``linear_unit`` (metres by default; none of these formats states a unit).
A GLB scene is flattened with its node transforms applied. glTF's own
convention is y up: pass ``up_axis="y"`` for such files and the mesh is
turned so that its y axis becomes z (x stays, the old z becomes -y, as
Blender's glTF importer does).

Watertightness is not required. A closed solid (a terrain "block" with
sides and a base, as 3D-printing tools export) is reduced to its
upward-facing triangles, which are the ground; the sides and base would
otherwise count the plan area twice.
"""

from __future__ import annotations

import io
import re
import struct

import numpy as np
import trimesh

from worksite_engine.site.decoded_size import UNBOUNDED, DecodedSizeLimits
from worksite_engine.site.errors import TerrainFileError
from worksite_engine.site.file_type import file_type_of
from worksite_engine.site.linear_units import conversion_notes, metres_per_unit
from worksite_engine.site.terrain_checks import check_tin
from worksite_engine.site.terrain_surface import TerrainSurface
from worksite_engine.site.tin_geometry import drop_unused_vertices

MESH_FILE_TYPES = ("stl", "obj", "ply", "glb")
_UPWARD_NORMAL_Z = 1.0e-6  # faces steeper than this are sides, not ground
_STL_HEADER_BYTES, _STL_FACE_BYTES = 84, 50  # binary STL: 80-byte header + uint32 count, then 50 bytes a face
_PLY_HEADER_SEARCH_BYTES = 1 << 16  # a PLY header is a few lines; its end_header lies well within this
_PLY_ELEMENT = re.compile(rb"^element\s+(vertex|face)\s+(\d+)\s*$", re.MULTILINE)


def parse_mesh(
    data: bytes,
    filename_or_type: str,
    *,
    linear_unit: str | None = None,
    up_axis: str = "z",
    limits: DecodedSizeLimits = UNBOUNDED,
) -> TerrainSurface:
    """Read an STL, OBJ, PLY or GLB mesh as a terrain TIN in metres.

    Parameters
    ----------
    data
        The file's bytes.
    filename_or_type
        The upload's file name (``site.stl``) or its type (``stl``).
    linear_unit
        Unit of the mesh coordinates; default metre.
    up_axis
        ``"z"`` (default) or ``"y"``: which mesh axis points up.
    limits
        The most points (vertices) and faces the mesh may hold: checked from a binary STL's or a PLY's
        header before it is read, and for every type (a GLB's with its instances counted) before the
        mesh is assembled.

    Returns
    -------
    TerrainSurface
        A TIN, vertices in m (x = easting, y = northing, z = elevation).

    Raises
    ------
    TerrainFileError
        The file cannot be read as that type, holds no triangles, has non-finite
        coordinates, or is flat in plan (not a ground surface).
    DecodedSizeError
        More points or faces than ``limits`` allow.
    """
    file_type = file_type_of(filename_or_type, MESH_FILE_TYPES, "mesh type the planner reads", TerrainFileError)
    label = f"The {file_type.upper()} mesh"
    if up_axis not in ("z", "y"):
        raise TerrainFileError(f"up_axis is {up_axis!r}; it must be 'z' or 'y'.", field="up_axis")
    _check_header_counts(data, file_type, label, limits)
    try:
        loaded = trimesh.load(io.BytesIO(data), file_type=file_type, process=False)
    except Exception as error:  # trimesh's loaders raise many types for damaged files
        raise TerrainFileError(
            f"The file could not be read as {file_type.upper()} ({type(error).__name__}: {error}); export it again."
        ) from None
    if isinstance(loaded, trimesh.Scene):
        meshes = [g for g in loaded.geometry.values() if isinstance(g, trimesh.Trimesh) and len(g.faces)]
        if not meshes:
            raise TerrainFileError(f"{label} holds no triangles; export the terrain surface as a mesh.")
        _check_scene_counts(loaded, label, limits)  # to_mesh() copies each geometry once per node using it
        loaded = loaded.to_mesh()
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise TerrainFileError(f"{label} holds no triangles (only points or lines); export the surface as a mesh.")
    limits.check("points", len(loaded.vertices), label)
    limits.check("faces", len(loaded.faces), label)
    vertices = np.array(loaded.vertices, dtype=np.float64)
    if not np.isfinite(vertices).all():
        bad = int((~np.isfinite(vertices).all(axis=1)).sum())
        raise TerrainFileError(
            f"{label} has {bad} vertex(es) with NaN or infinite coordinates; fix them and export again."
        )
    unit = linear_unit or "meter"
    factor = metres_per_unit(unit)
    if linear_unit is None:
        unit_notes = [f"{file_type.upper()} files do not state a unit; coordinates were read as metres."]
    else:
        unit_notes = conversion_notes(unit, unit)
    notes = list(unit_notes)
    if up_axis == "y":
        vertices = np.column_stack([vertices[:, 0], -vertices[:, 2], vertices[:, 1]])
        notes.append("Turned the mesh from y-up to z-up.")
    # process=True merges the duplicate corners STL stores per triangle into shared vertices.
    mesh = trimesh.Trimesh(vertices * factor, np.array(loaded.faces, dtype=np.int64), process=True)
    faces = np.array(mesh.faces, dtype=np.int64)
    if mesh.is_watertight and mesh.is_winding_consistent and len(faces):
        if mesh.volume < 0.0:
            mesh.invert()
        upward = np.array(mesh.face_normals)[:, 2] > _UPWARD_NORMAL_Z
        notes.append(
            f"The mesh is a closed solid: kept its {int(upward.sum())} upward-facing triangles as the ground and "
            f"dropped {int((~upward).sum())} (sides and base)."
        )
        faces = np.array(mesh.faces, dtype=np.int64)[upward]
    vertices_m, faces, _ = drop_unused_vertices(np.array(mesh.vertices, dtype=np.float64), faces)
    check_tin(vertices_m, faces, label)
    return TerrainSurface(
        source_format=file_type,
        source_linear_unit=unit,
        vertices_m=vertices_m,
        faces=faces,
        notes=tuple(notes),
        unit_notes=tuple(unit_notes),
    )


def _check_header_counts(data: bytes, file_type: str, label: str, limits: DecodedSizeLimits) -> None:
    """Refuse a binary STL or a PLY whose header declares more faces or points than ``limits`` allow."""
    if file_type == "stl" and len(data) >= _STL_HEADER_BYTES and not data.lstrip().startswith(b"solid"):
        (face_count,) = struct.unpack_from("<I", data, 80)
        limits.check("faces", face_count, f"{label}'s header declares that it")
    elif file_type == "ply":
        header = data[:_PLY_HEADER_SEARCH_BYTES].split(b"end_header", 1)[0]
        for element, count in _PLY_ELEMENT.findall(header):
            if element == b"vertex":
                limits.check("points", int(count), f"{label}'s header declares that it")
            else:
                limits.check("faces", int(count), f"{label}'s header declares that it")


def _check_scene_counts(scene: trimesh.Scene, label: str, limits: DecodedSizeLimits) -> None:
    """Refuse a scene whose nodes place more points or faces than ``limits`` allow, before it is flattened."""
    points = faces = 0
    for node in scene.graph.nodes_geometry:
        geometry = scene.geometry.get(scene.graph[node][1])
        if isinstance(geometry, trimesh.Trimesh):
            points += len(geometry.vertices)
            faces += len(geometry.faces)
    limits.check("points", points, f"{label}, with each node's copy of its geometry,")
    limits.check("faces", faces, f"{label}, with each node's copy of its geometry,")
