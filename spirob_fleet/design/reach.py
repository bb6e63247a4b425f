"""Reachable sets of a point carried by a joint chain, on a grid (the workspace of Figure 2B and 2E).

The set is built from the tip toward the base: a set of points in the frame of unit j is turned by
every joint angle within joint j's limits and moved along unit j+1, and so on to the clamped base.
Each grid cell keeps one genuinely reachable point (the exact image of a configuration, not the cell's
centre), so no rounding error builds up along the chain; angles are stepped finely enough that a
turned point moves less than a cell. The area is the number of cells reached times a cell's area.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from spirob_fleet.design.chain import JointChain, forward_points_m
from spirob_fleet.errors import DesignError

_MAX_BATCH_POINTS = 1_500_000
"""Points turned at once (bounds the memory of one step to some tens of MB)."""


def _thin(points: np.ndarray, cell_m: float) -> np.ndarray:
    """One point per occupied grid cell (the first found)."""
    if len(points) == 0:
        return points
    keys = np.floor(points / cell_m).astype(np.int64)
    _, first = np.unique(keys[:, 0] * (1 << 32) + keys[:, 1], return_index=True)
    return points[np.sort(first)]


def _turn_and_move(points: np.ndarray, limit_rad: float, shift_m: float, cell_m: float) -> np.ndarray:
    """Every image of the points under a turn within ±limit, then a shift along +x; thinned."""
    if len(points) == 0:
        return points
    reach_m = float(np.hypot(points[:, 0], points[:, 1]).max())
    count = max(2, math.ceil(2.0 * limit_rad * reach_m / (0.7 * cell_m)) + 1)
    angles = np.linspace(-limit_rad, limit_rad, count)
    per_batch = max(1, _MAX_BATCH_POINTS // len(points))
    found = []
    for start in range(0, count, per_batch):
        a = angles[start : start + per_batch]
        c, s = np.cos(a)[:, None], np.sin(a)[:, None]
        x = c * points[None, :, 0] - s * points[None, :, 1] + shift_m
        y = s * points[None, :, 0] + c * points[None, :, 1]
        found.append(_thin(np.column_stack([x.ravel(), y.ravel()]), cell_m))
    return _thin(np.vstack(found), cell_m)


def reachable_points_m(chain: JointChain, seeds_m: Mapping[int, np.ndarray], cell_m: float) -> np.ndarray:
    """Points (m, 2) in the base frame (base at the origin, straight body along +x) that a point fixed in
    unit j's frame — origin at unit j's base-side joint, +x toward the tip — reaches, for every seed.

    `seeds_m[j]` holds points (k, 2) fixed to unit j; one point per grid cell of size `cell_m` is kept.
    """
    if not cell_m > 0:
        raise DesignError(f"grid cell must be > 0, got {cell_m}")
    bad = [j for j in seeds_m if not 0 <= j < chain.n_units]
    if bad:
        raise DesignError(f"seed units {bad} outside 0..{chain.n_units - 1}")
    points = np.zeros((0, 2))
    for j in range(chain.n_units):
        if j > 0:
            points = _turn_and_move(points, float(chain.bend_limit_rad[j - 1]), float(chain.link_length_m[j]),
                                    cell_m)
        if j in seeds_m and len(seeds_m[j]):
            points = _thin(np.vstack([points, np.asarray(seeds_m[j], dtype=float)]), cell_m)
    return points


def tip_points_m(chain: JointChain, cell_m: float) -> np.ndarray:
    """The tip's reachable set in the base frame."""
    return reachable_points_m(chain, {0: np.array([[chain.link_length_m[0], 0.0]])}, cell_m)


def area_m2(points_m: np.ndarray, cell_m: float) -> float:
    """Area of a set given as one point per grid cell."""
    return len(_thin(points_m, cell_m)) * cell_m * cell_m


def envelope_m(chain: JointChain, side: int = 1, steps_per_joint: int = 8) -> np.ndarray:
    """The tip's outer envelope (Figure 2E), base to tip: joints bend one after another from the base,
    each swept from straight to its limit toward `side` while the ones before it stay at theirs and
    the rest of the body stays straight.

    Each such shape is the curled spiral's outer part with the rest of the body laid along its tangent:
    the tip draws the spiral's involute, itself close to a logarithmic spiral (the paper's observation).
    """
    if side not in (1, -1):
        raise DesignError(f"side must be +1 or -1, got {side}")
    n_joints = chain.n_units - 1
    q = np.zeros(n_joints)
    tips = [forward_points_m(chain, q)[-1]]
    for j in range(n_joints - 1, -1, -1):
        for fraction in np.linspace(0.0, 1.0, steps_per_joint + 1)[1:]:
            q[j] = side * fraction * chain.bend_limit_rad[j]
            tips.append(forward_points_m(chain, q)[-1])
    return np.array(tips)
