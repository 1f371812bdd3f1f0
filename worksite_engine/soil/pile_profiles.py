"""Pile profiles in the pile's own frame, for numpy and for CasADi, and the bucket's fill area.

Frame: ``x_m`` is the horizontal distance into the pile from its toe, ``y_m``
the height above the toe. Every profile gives its surface height
``height_m(x)`` for numbers and numpy arrays and ``height_ca(x)`` for CasADi
SX/MX symbols; both come from one formula per profile (the polyline's numpy
form is ``np.interp``, checked against its symbolic form by the tests).

Profiles:

* :class:`ParabolaPile` - report sec. 2.2.2.4 ("a parabola function will be
  employed to represent the stockpile"). The report gives no coefficients; in
  its digging frame (eq. 86-89: the tip starts at the toe (4, 0) m and stays in
  x in [0, 4], z in [0, 3]) the parabola that fills that box is
  z = 3 - (3/16) x_b^2, i.e. :func:`report_parabola` (3 m high, crest 4 m in).
* :class:`StraightPile` and :class:`CurvedPile` - the straight-line and curve
  profiles of report sec. 4.4 (no equations given): a constant-slope face with
  an optional flat crest, and a smooth face y = H tanh(tan(slope) x / H).
* :class:`PolylinePile` - a terrain cross-section, linear between points.

Parameters. Each profile's shape is a fixed formula of a few numbers, its ``parameter_values()``
(a parabola's crest height and distance, a polyline's distances and heights). The formula is
written once, :meth:`PileProfile.formula`, over a parameter vector that may be numbers or CasADi
symbols, so an optimal-control problem can take a pile's shape as NLP parameters: every pile of
one ``structure_key()`` (a kind, and for a polyline its point count) then shares one built and
compiled problem (issue 25; docs/model-decisions.md).

Fill area. The report's digging constraint (sec. 2.2.2.5: "the cross-sectional
area A should be greater or equal to 1 m^2", the shaded area of its Fig. 20, and
the state A of eq. 142/150) is the area between the bucket-tip path and the pile
surface above it. As the tip advances dx into the pile at depth d = h(x) - y
below the surface it cuts a strip d dx, so

    dA/dt = max(h(x) - y, 0) * dx/dt,          A = integral of max(h(x) - y, 0) dx

along the path (signed: backing out releases material). A tip that rises
vertically adds nothing: the column above it is already counted.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import casadi as ca
import numpy as np

from worksite_engine.soil.errors import PileProfileError


class _Ops(NamedTuple):
    """The few nonlinear operations the profiles need, for one array library."""

    fmax: Callable[[Any, Any], Any]
    fmin: Callable[[Any, Any], Any]
    tanh: Callable[[Any], Any]


_NUMPY = _Ops(np.maximum, np.minimum, np.tanh)
_CASADI = _Ops(ca.fmax, ca.fmin, ca.tanh)


def _is_symbolic(value: Any) -> bool:
    return isinstance(value, ca.SX | ca.MX | ca.DM)


def _ops(*values: Any) -> _Ops:
    return _CASADI if any(_is_symbolic(v) for v in values) else _NUMPY


def _as_output(value: Any) -> Any:
    """Numpy results: a float for a scalar input, an array otherwise."""
    array = np.asarray(value, dtype=float)
    return float(array) if array.ndim == 0 else array


@dataclass(frozen=True)
class PileProfile(ABC):
    """A pile surface y = h(x) in the pile frame (x from the toe into the pile, y up, metres)."""

    kind: ClassVar[str]
    # True when h is linear between breakpoints, so fill areas integrate exactly.
    piecewise_linear: ClassVar[bool]

    @abstractmethod
    def parameter_values(self) -> tuple[float, ...]:
        """The numbers :meth:`formula` takes, in :meth:`parameter_names` order."""

    @abstractmethod
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the shape's parameters (an NLP's parameter names), with units."""

    def structure_key(self) -> str:
        """What fixes the formula's form: piles with equal keys differ only in their parameter values."""
        return self.kind

    @classmethod
    @abstractmethod
    def formula(cls, x: Any, values: Any, ops: _Ops) -> Any:
        """The surface height at x for parameter vector ``values`` (numbers or CasADi symbols)."""

    def _height(self, x: Any, ops: _Ops) -> Any:
        return self.formula(x, self.parameter_values(), ops)

    def parametric_height_ca(self, x: Any, values: Any) -> Any:
        """h(x) for this pile's structure with the shape's parameters ``values`` (CasADi symbols): a pile
        of the same structure_key is then a change of parameter values, not of the expression."""
        return self.formula(x, values, _CASADI)

    @abstractmethod
    def breakpoints_m(self) -> tuple[float, ...]:
        """Distances where h has a kink (the toe, a crest edge, polyline vertices)."""

    @abstractmethod
    def to_spec(self) -> dict[str, Any]:
        """The profile as a spec for :func:`pile_profile_from_spec`."""

    def height_m(self, x_m: Any) -> Any:
        """Surface height (m) at distances ``x_m`` (m) from the toe; a float for a scalar."""
        return _as_output(self._height(np.asarray(x_m, dtype=float), _NUMPY))

    def height_ca(self, x: Any) -> Any:
        """Surface height (m) as a CasADi expression of ``x`` (SX, MX or DM, m from the toe)."""
        return self._height(x, _CASADI)

    def depth_m(self, x_m: Any, y_m: Any) -> Any:
        """Depth of a point below the surface, max(h(x) - y, 0) (m); zero above the pile. Numpy or CasADi."""
        ops = _ops(x_m, y_m)
        if ops is _NUMPY:
            return _as_output(np.maximum(self.height_m(x_m) - np.asarray(y_m, dtype=float), 0.0))
        return ca.fmax(self.height_ca(x_m) - y_m, 0.0)

    def surface_residual_m(self, x_m: Any, y_m: Any) -> Any:
        """y - h(x) (m): zero on the surface; the report's terminal constraint h(X_f) = 0 (eq. 125)."""
        if _ops(x_m, y_m) is _NUMPY:
            return _as_output(np.asarray(y_m, dtype=float) - self.height_m(x_m))
        return y_m - self.height_ca(x_m)

    def fill_area_rate_m2_s(self, x_m: Any, y_m: Any, x_rate_m_s: Any) -> Any:
        """dA/dt = max(h(x) - y, 0) * dx/dt (m^2/s), the right-hand side of the fill-area state. Numpy or CasADi."""
        return self.depth_m(x_m, y_m) * x_rate_m_s


def _tan_slope(slope_rad: float, name: str) -> float:
    if not 0.0 < slope_rad < math.pi / 2:
        raise PileProfileError(f"{name} = {slope_rad:g} rad must lie strictly between 0 and pi/2")
    return math.tan(slope_rad)


def _positive(value: float, name: str) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise PileProfileError(f"{name} = {value:g} must be a positive, finite number of metres")


@dataclass(frozen=True)
class ParabolaPile(PileProfile):
    """y = h (x / L) (2 - x / L) for 0 <= x <= 2 L, zero outside: crest of height h at distance L from the toe.

    In the report's digging frame (toe at x_b = L, pile toward -x) this is z = h - (h / L^2) x_b^2.
    """

    peak_height_m: float
    peak_distance_m: float

    kind: ClassVar[str] = "parabola"
    piecewise_linear: ClassVar[bool] = False

    def __post_init__(self) -> None:
        _positive(self.peak_height_m, "peak_height_m")
        _positive(self.peak_distance_m, "peak_distance_m")

    def parameter_values(self) -> tuple[float, ...]:
        return (self.peak_height_m, self.peak_distance_m)

    def parameter_names(self) -> tuple[str, ...]:
        return ("pile_peak_height_m", "pile_peak_distance_m")

    @classmethod
    def formula(cls, x: Any, values: Any, ops: _Ops) -> Any:
        height, distance = values[0], values[1]
        s = ops.fmin(ops.fmax(x, 0.0), 2.0 * distance) / distance
        return height * s * (2.0 - s)

    def breakpoints_m(self) -> tuple[float, ...]:
        return (0.0, 2.0 * self.peak_distance_m)

    def to_spec(self) -> dict[str, Any]:
        return {"profile": self.kind, "peak_height_m": self.peak_height_m, "peak_distance_m": self.peak_distance_m}


def report_parabola() -> ParabolaPile:
    """The report's digging pile (sec. 2.2.2.4-2.2.2.5): 3 m high, crest 4 m from the toe.

    The report publishes no coefficients. Its digging bounds (eq. 88-89: x in [0, 4] m,
    z in [0, 3] m) and start at the toe (4, 0) (eq. 86) fix the parabola z = 3 - (3/16) x_b^2.
    """
    return ParabolaPile(peak_height_m=3.0, peak_distance_m=4.0)


@dataclass(frozen=True)
class StraightPile(PileProfile):
    """A straight face y = tan(slope) x from the toe, flat beyond ``crest_height_m`` when one is given."""

    slope_rad: float
    crest_height_m: float | None = None

    kind: ClassVar[str] = "straight"
    piecewise_linear: ClassVar[bool] = True

    def __post_init__(self) -> None:
        _tan_slope(self.slope_rad, "slope_rad")
        if self.crest_height_m is not None:
            _positive(self.crest_height_m, "crest_height_m")

    def parameter_values(self) -> tuple[float, ...]:
        slope = math.tan(self.slope_rad)
        return (slope,) if self.crest_height_m is None else (slope, self.crest_height_m)

    def parameter_names(self) -> tuple[str, ...]:
        return ("pile_slope_tan",) if self.crest_height_m is None else ("pile_slope_tan", "pile_crest_height_m")

    def structure_key(self) -> str:
        return self.kind if self.crest_height_m is None else f"{self.kind}/crest"

    @classmethod
    def formula(cls, x: Any, values: Any, ops: _Ops) -> Any:
        face = values[0] * ops.fmax(x, 0.0)
        return face if len(values) == 1 else ops.fmin(face, values[1])

    def breakpoints_m(self) -> tuple[float, ...]:
        if self.crest_height_m is None:
            return (0.0,)
        return (0.0, self.crest_height_m / math.tan(self.slope_rad))

    def to_spec(self) -> dict[str, Any]:
        spec: dict[str, Any] = {"profile": self.kind, "slope_rad": self.slope_rad}
        if self.crest_height_m is not None:
            spec["crest_height_m"] = self.crest_height_m
        return spec


@dataclass(frozen=True)
class CurvedPile(PileProfile):
    """A smooth concave face y = H tanh(tan(toe_slope) x / H): slope ``toe_slope_rad`` at the toe, height H far in."""

    toe_slope_rad: float
    max_height_m: float

    kind: ClassVar[str] = "curve"
    piecewise_linear: ClassVar[bool] = False

    def __post_init__(self) -> None:
        _tan_slope(self.toe_slope_rad, "toe_slope_rad")
        _positive(self.max_height_m, "max_height_m")

    def parameter_values(self) -> tuple[float, ...]:
        return (math.tan(self.toe_slope_rad), self.max_height_m)

    def parameter_names(self) -> tuple[str, ...]:
        return ("pile_toe_slope_tan", "pile_max_height_m")

    @classmethod
    def formula(cls, x: Any, values: Any, ops: _Ops) -> Any:
        slope, height = values[0], values[1]
        return height * ops.tanh(slope * ops.fmax(x, 0.0) / height)

    def breakpoints_m(self) -> tuple[float, ...]:
        return (0.0,)

    def to_spec(self) -> dict[str, Any]:
        return {"profile": self.kind, "toe_slope_rad": self.toe_slope_rad, "max_height_m": self.max_height_m}


@dataclass(frozen=True)
class PolylinePile(PileProfile):
    """A cross-section through points (distance from the toe, height), linear between them.

    Beyond the first and last points the end heights are held. The CasADi form is the
    same interpolation written as a sum of ramps, h = y0 + sum_i (s_i - s_{i-1}) max(x - x_i, 0)
    on x clamped to the point range, so it works for SX and MX alike.
    """

    distances_m: tuple[float, ...]
    heights_m: tuple[float, ...]

    kind: ClassVar[str] = "polyline"
    piecewise_linear: ClassVar[bool] = True

    def __post_init__(self) -> None:
        check_cross_section(self.distances_m, self.heights_m)
        object.__setattr__(self, "distances_m", tuple(float(v) for v in self.distances_m))
        object.__setattr__(self, "heights_m", tuple(float(v) for v in self.heights_m))

    @classmethod
    def from_cross_section(
        cls,
        distances_m: Sequence[float],
        elevations_m: Sequence[float],
        toe_distance_m: float | None = None,
        toe_elevation_m: float | None = None,
    ) -> PolylinePile:
        """A profile from a terrain section, shifted so that the toe (default: the first point) is the origin."""
        check_cross_section(distances_m, elevations_m)
        x0 = float(distances_m[0]) if toe_distance_m is None else float(toe_distance_m)
        y0 = float(elevations_m[0]) if toe_elevation_m is None else float(toe_elevation_m)
        return cls(tuple(float(d) - x0 for d in distances_m), tuple(float(e) - y0 for e in elevations_m))

    def parameter_values(self) -> tuple[float, ...]:
        return (*self.distances_m, *self.heights_m)

    def parameter_names(self) -> tuple[str, ...]:
        count = len(self.distances_m)
        return (*(f"pile_distance_{k}_m" for k in range(count)), *(f"pile_height_{k}_m" for k in range(count)))

    def structure_key(self) -> str:
        return f"{self.kind}/{len(self.distances_m)}"

    @classmethod
    def formula(cls, x: Any, values: Any, ops: _Ops) -> Any:
        """The interpolation as a sum of ramps over the point range (every ramp kept, even one whose slope
        does not change, so that the expression's form depends on the point count alone)."""
        count = len(values) // 2
        xs, ys = values[:count], values[count:]
        clamped = ops.fmin(ops.fmax(x, xs[0]), xs[count - 1])
        height = ys[0] + 0.0 * clamped
        previous: Any = 0.0
        for k in range(count - 1):
            slope = (ys[k + 1] - ys[k]) / (xs[k + 1] - xs[k])
            height = height + (slope - previous) * ops.fmax(clamped - xs[k], 0.0)
            previous = slope
        return height

    def height_m(self, x_m: Any) -> Any:
        return _as_output(np.interp(np.asarray(x_m, dtype=float), self.distances_m, self.heights_m))

    def breakpoints_m(self) -> tuple[float, ...]:
        return self.distances_m

    def to_spec(self) -> dict[str, Any]:
        return {"profile": self.kind, "distances_m": list(self.distances_m), "heights_m": list(self.heights_m)}


def check_cross_section(distances_m: Sequence[float], heights_m: Sequence[float]) -> None:
    """Refuse a cross-section that is not at least two finite points with strictly increasing distance."""
    if isinstance(distances_m, str | bytes) or isinstance(heights_m, str | bytes):
        raise PileProfileError("a cross-section needs lists of numbers for distances_m and heights_m")
    try:
        xs = np.asarray(distances_m, dtype=float)
        ys = np.asarray(heights_m, dtype=float)
    except (TypeError, ValueError) as exc:
        raise PileProfileError(f"a cross-section needs lists of numbers ({exc})") from exc
    if xs.ndim != 1 or ys.ndim != 1 or xs.size != ys.size:
        raise PileProfileError(
            f"a cross-section needs as many heights as distances (got {xs.size} distances, {ys.size} heights)"
        )
    if xs.size < 2:
        raise PileProfileError(f"a cross-section needs at least 2 points (got {xs.size})")
    if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(ys))):
        raise PileProfileError("a cross-section's distances and heights must all be finite")
    steps = np.diff(xs)
    if np.any(steps <= 0.0):
        k = int(np.argmax(steps <= 0.0))
        raise PileProfileError(
            f"cross-section distances must increase strictly: point {k + 1} ({xs[k + 1]:g} m) "
            f"does not lie beyond point {k} ({xs[k]:g} m)"
        )


def pile_frame_coordinates(x_m: Any, z_m: Any, toe_x_m: float, toe_z_m: float, facing: int) -> tuple[Any, Any]:
    """World (x, z) of a point to the pile frame (distance into the pile from the toe, height above it).

    ``facing`` is +1 when the pile lies toward +x of its toe and -1 toward -x (the report's
    digging frame, eq. 86: toe at (4, 0), the bucket moving toward -x). Plain arithmetic, so it
    works for numbers, numpy arrays and CasADi symbols.
    """
    if facing not in (1, -1):
        raise PileProfileError(f"facing = {facing!r} must be +1 or -1")
    return facing * (x_m - toe_x_m), z_m - toe_z_m


def fill_area_m2(
    profile: PileProfile, path_x_m: Sequence[float], path_y_m: Sequence[float], max_step_m: float = 0.005
) -> float:
    """Cross-sectional area (m^2) between a bucket-tip path and the pile surface above it.

    A = integral along the path of max(h(x) - y, 0) dx, the path being straight between its
    points (pile frame, metres). Exact for the piecewise-linear profiles (each path segment is
    split at the profile's kinks and at the depth's zero crossings); for curved profiles the
    segments are further split to at most ``max_step_m``, an error of about
    curvature * max_step_m^2 / 12 per metre of path.

    Parameters
    ----------
    profile : PileProfile
        The pile surface.
    path_x_m, path_y_m : sequence of float
        The tip's path, at least two points, in the pile frame (m).
    max_step_m : float
        Longest sub-step along x on a curved profile (m).
    """
    xs = np.asarray(path_x_m, dtype=float)
    ys = np.asarray(path_y_m, dtype=float)
    if xs.ndim != 1 or xs.shape != ys.shape or xs.size < 2:
        raise PileProfileError("a bucket path needs at least 2 points with as many heights as distances")
    if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(ys))):
        raise PileProfileError("a bucket path's coordinates must all be finite")
    if not max_step_m > 0.0:
        raise PileProfileError("max_step_m must be positive")
    kinks = np.asarray(profile.breakpoints_m(), dtype=float)
    area = 0.0
    for x0, x1, y0, y1 in zip(xs[:-1], xs[1:], ys[:-1], ys[1:], strict=True):
        dx = x1 - x0
        if dx == 0.0:
            continue  # a vertical move cuts no new strip
        inside = kinks[(kinks > min(x0, x1)) & (kinks < max(x0, x1))]
        t = np.concatenate(([0.0, 1.0], (inside - x0) / dx))
        if not profile.piecewise_linear:
            t = np.concatenate((t, np.linspace(0.0, 1.0, int(math.ceil(abs(dx) / max_step_m)) + 1)))
        t = np.unique(t)
        depth = profile.height_m(x0 + t * dx) - (y0 + t * (y1 - y0))
        d0, d1, piece = depth[:-1], depth[1:], np.diff(t) * dx
        both = (d0 >= 0.0) & (d1 >= 0.0)
        crossing = (d0 * d1) < 0.0
        positive = np.maximum(d0, d1)
        span = np.where(crossing, np.abs(d0) + np.abs(d1), 1.0)
        strips = np.where(both, 0.5 * (d0 + d1), np.where(crossing, positive**2 / (2.0 * span), 0.0))
        area += float(np.sum(strips * piece))
    return area


_SPEC_FIELDS: dict[str, tuple[type[PileProfile], tuple[str, ...], tuple[str, ...]]] = {
    # kind: (class, required keys, optional keys)
    "parabola": (ParabolaPile, ("peak_height_m", "peak_distance_m"), ()),
    "straight": (StraightPile, ("slope_rad",), ("crest_height_m",)),
    "curve": (CurvedPile, ("toe_slope_rad", "max_height_m"), ()),
    "polyline": (PolylinePile, ("distances_m", "heights_m"), ()),
}


def _spec_number(kind: str, key: str, raw: Any) -> float:
    if isinstance(raw, bool) or not isinstance(raw, int | float) or not math.isfinite(raw):
        raise PileProfileError(f"{kind} pile: {key} = {raw!r} must be a finite number")
    return float(raw)


def _spec_numbers(kind: str, key: str, raw: Any) -> tuple[float, ...]:
    if not isinstance(raw, list | tuple):
        raise PileProfileError(f"{kind} pile: {key} must be a list of numbers")
    return tuple(_spec_number(kind, f"{key}[{k}]", item) for k, item in enumerate(raw))


def pile_profile_from_spec(spec: Mapping[str, Any]) -> PileProfile:
    """Build a profile from ``{"profile": kind, ...parameters}``.

    Kinds and parameters (pile frame, metres and radians):

    * ``parabola``: ``peak_height_m``, ``peak_distance_m``
    * ``straight``: ``slope_rad``, optional ``crest_height_m``
    * ``curve``: ``toe_slope_rad``, ``max_height_m``
    * ``polyline``: ``distances_m``, ``heights_m`` (lists; at least 2 points, distances strictly increasing)

    Raises
    ------
    PileProfileError
        For an unknown kind, a missing or unknown parameter, or a non-physical value.
    """
    if not isinstance(spec, Mapping):
        raise PileProfileError("a pile profile must be a mapping with a 'profile' key")
    kind = spec.get("profile")
    if kind not in _SPEC_FIELDS:
        raise PileProfileError(f"unknown pile profile {kind!r}; known profiles are {', '.join(_SPEC_FIELDS)}")
    cls, required, optional = _SPEC_FIELDS[kind]
    params = {k: v for k, v in spec.items() if k != "profile"}
    unknown = sorted(set(params) - set(required) - set(optional))
    if unknown:
        raise PileProfileError(
            f"{kind} pile: {unknown[0]!r} is not a parameter; it takes {', '.join((*required, *optional))}"
        )
    missing = [k for k in required if k not in params]
    if missing:
        raise PileProfileError(f"{kind} pile: {missing[0]!r} is missing")
    if cls is PolylinePile:
        values: dict[str, Any] = {k: _spec_numbers(kind, k, v) for k, v in params.items()}
    else:
        values = {k: _spec_number(kind, k, v) for k, v in params.items()}
    try:
        return cls(**values)
    except PileProfileError as exc:
        raise PileProfileError(f"{kind} pile: {exc}") from exc
