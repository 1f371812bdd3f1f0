"""Radau collocation on one interval: the coefficients and the interval's residuals and quadratures
(the transcription of :mod:`.problem`)."""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from worksite_engine.vehicle.control_models import ControlModel


def radau_coefficients(degree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lagrange-basis coefficients on [0, 1] at 0 and the Radau points.

    Returns (C, D, B): C[r, j] is the derivative of basis polynomial r at
    point j, D[r] its value at 1 (the interval's end) and B[r] its integral
    over [0, 1] (quadrature weights).
    """
    tau = np.concatenate([[0.0], np.asarray(ca.collocation_points(degree, "radau"))])
    size = degree + 1
    derivative, continuity, quadrature = np.zeros((size, size)), np.zeros(size), np.zeros(size)
    for r in range(size):
        basis = np.poly1d([1.0])
        for k in range(size):
            if k != r:
                basis *= np.poly1d([1.0, -tau[k]]) / (tau[r] - tau[k])
        continuity[r] = basis(1.0)
        slope = np.polyder(basis)
        derivative[r] = [slope(t) for t in tau]
        quadrature[r] = np.polyint(basis)(1.0)
    return derivative, continuity, quadrature


def radau_interval_function(model: ControlModel, integrands: Sequence[ca.Function], degree: int) -> ca.Function:
    """Collocation on one interval: (x0, Xc, u, p, h) -> (scaled residuals, x_end, integrals), the Radau
    quadratures of ``integrands`` (the model's fuel rate first), one row each."""
    d = degree
    derivative, continuity, quadrature = radau_coefficients(d)
    x0 = ca.SX.sym("x0", model.state_count)
    xc = ca.SX.sym("xc", model.state_count, d)
    u = ca.SX.sym("u", model.control_count)
    p = ca.SX.sym("p", len(model.parameter_names))
    h = ca.SX.sym("h")
    points = [x0] + [xc[:, j] for j in range(d)]
    scale = ca.DM(model.state_scale)
    residuals: list[ca.SX] = []
    integrals: list[ca.SX | float] = [0.0] * len(integrands)
    for j in range(1, d + 1):
        slope = sum(derivative[r, j] * points[r] for r in range(d + 1))
        residuals.append((h * model.dynamics(points[j], u, p) - slope) / scale)
        for i, integrand in enumerate(integrands):
            integrals[i] = integrals[i] + quadrature[j] * h * integrand(points[j], u, p)
    x_end = sum(continuity[r] * points[r] for r in range(d + 1))
    return ca.Function("radau_interval", [x0, xc, u, p, h], [ca.vertcat(*residuals), x_end, ca.vertcat(*integrals)])
