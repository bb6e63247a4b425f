"""Fit a logarithmic spiral ρ = a·e^{bθ} to points of a curled central axis; local radii of curvature.

The fit does not assume where the centre is nor which angle each point has: for a candidate centre
the points' polar angles are unwrapped along the body and ln ρ is regressed on θ (a line of slope
b); the centre is the one that makes that line fit best (least squares over the log-radius
residuals, from several starting guesses).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares


@dataclass(frozen=True, slots=True)
class SpiralFit:
    """The fitted spiral: ρ = a·e^{bθ} about `centre_m`, and the rms of ln ρ residuals."""

    a_m: float
    b: float
    centre_m: tuple[float, float]
    rms_log_residual: float
    turns: float


def _polar(points: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    rel = points - centre
    rho = np.hypot(rel[:, 0], rel[:, 1])
    theta = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))
    if theta[-1] < theta[0]:  # turning clockwise: measure angles the other way
        theta = -theta
    return rho, theta - theta[0]


def _line(points: np.ndarray, centre: np.ndarray) -> tuple[float, float, np.ndarray, np.ndarray]:
    rho, theta = _polar(points, centre)
    log_rho = np.log(np.maximum(rho, 1e-12))
    b, ln_a = np.polyfit(theta, log_rho, 1)
    return float(b), float(ln_a), log_rho - (ln_a + b * theta), theta


def fit_log_spiral(points_xy: np.ndarray) -> SpiralFit:
    """Fit ρ = a·e^{bθ} to planar points ordered from the spiral's inside (tip) outwards (base)."""
    pts = np.asarray(points_xy, float)[:, :2]
    if len(pts) < 4:
        raise ValueError("a spiral fit needs at least 4 points")
    span = float(np.ptp(pts, axis=0).max())
    starts = [pts.mean(axis=0), pts[:3].mean(axis=0)]
    starts += [pts[0] + span * 0.1 * np.array([np.cos(a), np.sin(a)]) for a in np.linspace(0, 2 * np.pi, 8,
                                                                                         endpoint=False)]
    best = None
    for start in starts:
        res = least_squares(lambda c: _line(pts, c)[2], start, x_scale=span)
        if best is None or res.cost < best.cost:
            best = res
    assert best is not None
    b, ln_a, resid, theta = _line(pts, best.x)
    return SpiralFit(float(np.exp(ln_a)), b, (float(best.x[0]), float(best.x[1])),
                     float(np.sqrt(np.mean(resid**2))), float(theta[-1] / (2 * np.pi)))


def circumradii_m(points_xy: np.ndarray) -> np.ndarray:
    """Radius of the circle through each three consecutive points (the local radius of curvature)."""
    p = np.asarray(points_xy, float)[:, :2]
    a, b, c = p[:-2], p[1:-1], p[2:]
    ab = np.linalg.norm(b - a, axis=1)
    bc = np.linalg.norm(c - b, axis=1)
    ca = np.linalg.norm(a - c, axis=1)
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    with np.errstate(divide="ignore"):
        return np.where(cross > 1e-15, ab * bc * ca / (2 * np.maximum(cross, 1e-300)), np.inf)
