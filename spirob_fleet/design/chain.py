"""The joint-link model of a planar SpiRob body that every prediction uses (Figure 2, Text S4's model).

The body is a chain of rigid units (their chords, tip = unit 0) joined by elastic joints. Joint j sits
between unit j and unit j+1 and bends either way up to its limit `bend_limit_rad[j]`: the angle at
which the two units' facing edges touch (the gap of the pattern, eq. (9)'s self-similar units make it
Δθ for a SpiRob). What the cables and friction make of the joints is left out: any set of joint angles
within the limits is taken as reachable (the paper's MuJoCo check of Figure 2E says all interior points
are). Three bodies of one contour (Figure 2B) differ only in their limits:

- `spirob`: the pattern's own gaps;
- `sr_l`: every gap reduced by 10° (SpiRob of less deformation), unit lengths unchanged;
- `cc_t`: a tapered constant-curvature body: each joint turns as far as a constant curvature equal to
  the SpiRob's base curvature (eq. (6) at θ0) turns it over the joint's two half units.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from spirob_fleet.design.model import SpiralDesign
from spirob_fleet.errors import DesignError

Variant = Literal["spirob", "sr_l", "cc_t"]
VARIANTS: tuple[Variant, ...] = ("spirob", "sr_l", "cc_t")
SR_L_GAP_REDUCTION_RAD = math.radians(10.0)
"""The paper's SR-L: 'we artificially reduce the gap between units by 10°' (Figure 2B)."""


@dataclass(frozen=True, slots=True, eq=False)
class JointChain:
    """A planar chain of units, tip (index 0) to base, with its joints' limits, cables and stiffness.

    Arrays of units have n entries; arrays of joints n − 1 (joint j between unit j and unit j+1).
    """

    name: str
    variant: Variant
    link_length_m: np.ndarray
    contact_offset_m: np.ndarray
    """Distance from the central axis to the unit's inner face, where it touches a wrapped object."""
    bend_limit_rad: np.ndarray
    cable_offset_m: np.ndarray
    """Moment arm of the curling cable about each joint (its hole's distance from the axis)."""
    stiffness_nm_rad: np.ndarray
    mass_kg: float

    @property
    def n_units(self) -> int:
        return len(self.link_length_m)

    @property
    def length_m(self) -> float:
        """The straight body's length (sum of the chords)."""
        return float(self.link_length_m.sum())


def joint_chain(
    design: SpiralDesign, stiffness_nm_rad: Sequence[float], variant: Variant = "spirob"
) -> JointChain:
    """The chain of a design (2-cable; a 3-cable arm is taken curling in its units' x-y plane, pulled by
    the cable farthest from the axis in y).

    `stiffness_nm_rad` holds the n − 1 joints' bending stiffness (the sim's elastic-layer model,
    `spirob_fleet.sim.elastic.joint_elastics`, is the one to pass: one model for sim and prediction).
    """
    if variant not in VARIANTS:
        raise DesignError(f"unknown body variant {variant!r}", hint=f"use one of: {', '.join(VARIANTS)}")
    units = design.units
    stiffness = np.asarray(stiffness_nm_rad, dtype=float)
    if stiffness.shape != (len(units) - 1,) or not np.all(stiffness >= 0):
        raise DesignError(
            f"need {len(units) - 1} non-negative joint stiffnesses for {design.name}, got {stiffness.shape}",
            hint="pass spirob_fleet.sim.elastic.joint_elastics(design.units, design.n_cables)",
        )
    lengths = np.array([u.length_m for u in units])
    contact = np.array([float(u.half_outline_m[1][1]) for u in units])
    gaps = np.array([u.max_bend_rad for u in units[:-1]])
    if variant == "spirob":
        limits = gaps
    elif variant == "sr_l":
        limits = gaps - SR_L_GAP_REDUCTION_RAD
        if np.any(limits <= 0):
            raise DesignError(
                f"{design.name}: gaps of {math.degrees(gaps.min()):.1f}° cannot be reduced by 10°",
                hint="SR-L needs a discretisation step Δθ above 10°",
            )
    else:
        kappa_base = design.curvature_per_m(design.theta0_rad)
        limits = kappa_base * 0.5 * (lengths[:-1] + lengths[1:])
    cable = np.array([float(np.abs(u.hole_positions_m[:, 1]).max()) for u in units[:-1]])
    return JointChain(
        name=design.name,
        variant=variant,
        link_length_m=lengths,
        contact_offset_m=contact,
        bend_limit_rad=limits,
        cable_offset_m=cable,
        stiffness_nm_rad=stiffness,
        mass_kg=design.mass_kg,
    )


def forward_points_m(chain: JointChain, joint_rad: np.ndarray) -> np.ndarray:
    """Joint positions (n + 1, 2) base → tip for joint angles (n − 1,) ; base at the origin along +x."""
    q = np.asarray(joint_rad, dtype=float)
    if q.shape != (chain.n_units - 1,):
        raise DesignError(f"need {chain.n_units - 1} joint angles, got {q.shape}")
    lengths = chain.link_length_m[::-1]  # base unit first
    heading = np.concatenate([[0.0], np.cumsum(q[::-1])])
    steps = lengths[:, None] * np.column_stack([np.cos(heading), np.sin(heading)])
    return np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])
