"""Fit a logarithmic spiral ρ = a·e^{bθ} to points of a curled central axis; local radii of curvature.

The fit does not assume where the centre is nor which angle each point has: for a candidate centre
the points' polar angles are unwrapped along the body and ln ρ is regressed on θ (a line of slope
b); the centre is the one that makes that line fit best (least squares over the log-radius
residuals: a grid over the points' box, then a pattern search; numpy only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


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

    lo, hi = pts.min(axis=0) - 0.2 * span, pts.max(axis=0) + 0.2 * span

    def cost(c: np.ndarray) -> float:
        # a spiral winds round its centre: far-away centres (where every point has nearly the same angle
        # and any line fits) and centres outside the points' box are not candidates
        if (c < lo).any() or (c > hi).any():
            return math.inf
        rho, theta = _polar(pts, c)
        if theta[-1] <= math.pi or rho.min() <= 0.0:
            return math.inf
        return float(np.sum(_line(pts, c)[2] ** 2))

    # a coarse grid over the points' box, then a shrinking pattern search from the best cells
    grid = [np.array([x, y]) for x in np.linspace(lo[0], hi[0], 25) for y in np.linspace(lo[1], hi[1], 25)]
    seeds = sorted(grid, key=cost)[:4]
    if not math.isfinite(cost(seeds[0])):
        raise ValueError("the points do not wind round any centre by more than half a turn")
    best_c, best_cost = seeds[0], cost(seeds[0])
    for c in seeds:
        step = span / 12
        c_cost = cost(c)
        while step > span * 1e-7:
            moved = False
            for d in ((step, 0.0), (-step, 0.0), (0.0, step), (0.0, -step)):
                trial = c + d
                t_cost = cost(trial)
                if t_cost < c_cost:
                    c, c_cost, moved = trial, t_cost, True
                    break
            if not moved:
                step /= 2
        if c_cost < best_cost:
            best_c, best_cost = c, c_cost
    b, ln_a, resid, theta = _line(pts, best_c)
    return SpiralFit(float(np.exp(ln_a)), b, (float(best_c[0]), float(best_c[1])),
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
