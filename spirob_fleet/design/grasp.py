"""Which objects a body can wrap, where it must hold them, and what load it then bears (Figure 2B, 2F).

The paper's Text S2 (its analytic grasp model) is not available; this model is derived here from the
joint-link chain (`chain.py`) and the geometry of eqs. (1)–(9), and its assumptions are these:

Wrapping. An object is a disc of diameter d in the curling plane. A run of units m..k (m nearer the
tip) wraps it when each unit's inner face is tangent to the disc at the unit's middle: unit i's axis
then runs at r_i = d/2 + e_i from the disc's centre (e_i: axis to inner face) and the unit subtends
2·atan(l_i / 2r_i) of the disc. The joint between two wrapping units must turn by the sum of their
half angles, which must not exceed its bend limit. The wrap *grasps* (the paper's definition) when it
covers more than half the disc: Σ 2·atan(l_i / 2r_i) > π. Units tipward of m leave the disc along
their tangent. Penetration of the body into itself or its base is not checked.

Load. A grasped object hangs in the wrap as in a hook (the pose of Figure 2G as far as the main text
shows it): the body from the base reaches the disc along a straight shank, the load F pulls the disc
along the shank, away from the base, and the disc bears on the wrap at the quarter turn. Contact is
taken frictionless (friction only adds capacity, so this is a lower bound in that pose). Joint j
holds while the cable's moment, tension × hole offset c_j, less the elastic layer's, k_j·q_j, covers
F × the joint's lever to the load line (ρ_j·cos φ_j for joints up to the quarter turn, r_k for the
shank's joints). The body's own weight (tens of grams) and the cable's friction in its holes are
neglected. The best wrap (the m..k that holds most) is the robot's grasp of that object.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from spirob_fleet.design.chain import JointChain
from spirob_fleet.errors import DesignError

STANDARD_GRAVITY_M_S2 = 9.80665
_SCAN_POINTS = 160
_BISECT_STEPS = 40


@dataclass(frozen=True, slots=True)
class Wrap:
    """Units m..k wrapping a disc: the angle they cover and the joint turns it needs."""

    first_unit: int
    last_unit: int
    wrap_rad: float
    centre_in_unit_m: tuple[float, float]
    """The disc's centre in the frame of `last_unit` (origin at its base-side joint, +x to the tip)."""


def _half_angles(chain: JointChain, diameter_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    radius = 0.5 * diameter_m + chain.contact_offset_m
    half = np.arctan(chain.link_length_m / (2.0 * radius))
    need = half[:-1] + half[1:]
    return radius, half, need


def _check_diameter(diameter_m: float) -> None:
    if not (math.isfinite(diameter_m) and diameter_m > 0):
        raise DesignError(f"object diameter must be > 0, got {diameter_m * 1000:g} mm")


def wraps(chain: JointChain, diameter_m: float) -> list[Wrap]:
    """Every run of units that grasps a disc of this diameter (covers > π within the bend limits)."""
    _check_diameter(diameter_m)
    radius, half, need = _half_angles(chain, diameter_m)
    conform = need <= chain.bend_limit_rad
    found = []
    for k in range(chain.n_units):
        total = 2.0 * half[k]
        m = k
        while True:
            if total > math.pi:
                centre = (0.5 * float(chain.link_length_m[k]), float(radius[k]))
                found.append(Wrap(m, k, total, centre))
            if m == 0 or not conform[m - 1]:
                break
            m -= 1
            total += 2.0 * half[m]
    return found


def hold_force_n(chain: JointChain, diameter_m: float, wrap: Wrap, tension_n: float) -> float:
    """The largest load (N) the wrap holds in the hook pose at this cable tension (0 if it cannot)."""
    radius, half, need = _half_angles(chain, diameter_m)
    m, k = wrap.first_unit, wrap.last_unit
    moment = tension_n * chain.cable_offset_m - chain.stiffness_nm_rad * np.where(
        (np.arange(chain.n_units - 1) >= m) & (np.arange(chain.n_units - 1) < k), need, 0.0
    )
    if np.any(moment[m:k] <= 0) or (k < chain.n_units - 1 and np.any(moment[k:] <= 0)):
        return 0.0
    best = math.inf
    polar = float(half[k])
    for j in range(k - 1, m - 1, -1):  # wrap joints from the shank to the quarter turn
        if polar >= math.pi / 2:
            break
        lever = float(radius[j + 1] / math.cos(half[j + 1])) * math.cos(polar)
        best = min(best, float(moment[j]) / lever)
        polar += 2.0 * float(half[j])
    for j in range(k, chain.n_units - 1):  # the shank, at the disc's radius from the load line
        best = min(best, float(moment[j]) / float(radius[k]))
    return best


@dataclass(frozen=True, slots=True)
class Hold:
    """The best grasp of one object: its wrap and the load it holds."""

    diameter_m: float
    wrap: Wrap | None
    load_n: float

    @property
    def load_kg(self) -> float:
        return self.load_n / STANDARD_GRAVITY_M_S2


def best_hold(chain: JointChain, diameter_m: float, tension_n: float) -> Hold:
    """The wrap of this object that holds the largest load at the given tension.

    For each last unit k only the shortest grasping wrap is tried: a longer one adds joints that must
    hold and none that helps, since the load bears at the quarter turn from unit k.
    """
    if not (math.isfinite(tension_n) and tension_n > 0):
        raise DesignError(f"cable tension must be > 0 N, got {tension_n:g}")
    best = Hold(diameter_m, None, 0.0)
    seen: set[int] = set()
    for wrap in wraps(chain, diameter_m):
        if wrap.last_unit in seen:
            continue
        seen.add(wrap.last_unit)
        load = hold_force_n(chain, diameter_m, wrap, tension_n)
        if best.wrap is None or load > best.load_n:
            best = Hold(diameter_m, wrap, load)
    return best


@dataclass(frozen=True, slots=True)
class GraspRange:
    """The diameters a body can grasp: [smallest, largest], or empty (both None)."""

    smallest_m: float | None
    largest_m: float | None
    gaps: bool
    """True when some diameter inside the range cannot be grasped (the range is not one interval)."""


def _graspable(chain: JointChain, diameter_m: float) -> bool:
    """Whether some run of conforming units covers more than π (each maximal run checked once)."""
    _, half, need = _half_angles(chain, diameter_m)
    breaks = np.flatnonzero(need > chain.bend_limit_rad) + 1  # a run ends where a joint cannot turn enough
    return any(2.0 * float(run.sum()) > math.pi for run in np.split(half, breaks))


def _edge(chain: JointChain, inside_m: float, outside_m: float) -> float:
    for _ in range(_BISECT_STEPS):
        mid = math.sqrt(inside_m * outside_m)
        if _graspable(chain, mid):
            inside_m = mid
        else:
            outside_m = mid
    return inside_m


def grasp_range(chain: JointChain) -> GraspRange:
    """Smallest and largest graspable diameters (a log scan from 1 % of the tip width to 2L/π, then
    bisection at both edges); beyond 2L/π no body of length L covers half a disc."""
    low = 0.01 * float(chain.contact_offset_m[0])
    high = 2.0 * chain.length_m / math.pi
    diameters = np.geomspace(low, high, _SCAN_POINTS)
    ok = np.array([_graspable(chain, float(d)) for d in diameters])
    if not ok.any():
        return GraspRange(None, None, False)
    first, last = int(np.argmax(ok)), int(len(ok) - 1 - np.argmax(ok[::-1]))
    smallest = float(diameters[0]) if first == 0 else _edge(chain, float(diameters[first]),
                                                            float(diameters[first - 1]))
    largest = float(diameters[-1]) if last == len(ok) - 1 else _edge(chain, float(diameters[last]),
                                                                     float(diameters[last + 1]))
    return GraspRange(smallest, largest, not bool(ok[first : last + 1].all()))
