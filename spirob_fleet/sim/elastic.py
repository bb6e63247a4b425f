"""Joint stiffness and damping of the elastic layer that links neighbouring units.

Model (stated, then calibrated by `stiffness_scale` from the device file): the layer is TPU 95A
with Young's modulus E (default 35 MPa, inside the 26–50 MPa range of TPU 95A datasheets) and it
bends like a short flexure whose bending length ℓ is one layer thickness t (the gap between units
at the layer is much shorter than t, and the units' own TPU bends with it over about t):

  2 cables: a strip across the body of width w (the unit's depth at that joint)
            k = E·I/ℓ, I = w·t³/12, ℓ = t   →  k = E·w·t²/12
  3 cables: a cylindrical elastic axis of diameter t
            k = E·I/ℓ, I = π·t⁴/64, ℓ = t   →  k = E·π·t³/64   (about both bending axes)

Stability armature: the tip joints are stiff springs on tiny units (fig3_planar's tip unit swings at
~4000 rad/s, beyond what a 1 ms explicit step integrates), so each joint gets a rotational
armature a = k/ω_max² that caps its own frequency at ω_max (default 0.1 rad per step, 100 rad/s at
1 ms: with 0.5/dt the 3-cable arms still flail under a step of cable tension). It is far below the
body's inertia at the base joints and dominates only at the units near the tip, where it slows the
tip's own ringing to ~16 Hz; quasi-static shapes (the spiral, wrapping) do not depend on it.

Damping is viscous with a ratio ζ (`damping_ratio`) against the inertia of the straight part of the
body beyond the joint: c = 2·ζ·√(k·I_distal). TPU is lossy; ζ ≈ 0.3–1 is typical of printed parts.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

TPU95A_MODULUS_PA = 35e6


@dataclass(frozen=True, slots=True)
class JointElastic:
    """Stiffness (N·m/rad) and damping (N·m·s/rad) of one joint."""

    stiffness_nm_rad: float
    damping_nms_rad: float
    armature_kg_m2: float


def layer_stiffness_nm_rad(thickness_m: float, width_m: float, n_cables: int, modulus_pa: float) -> float:
    """Bending stiffness of the elastic layer at one joint (see the module docstring)."""
    if n_cables == 3:
        return modulus_pa * math.pi * thickness_m**3 / 64.0
    return modulus_pa * width_m * thickness_m**2 / 12.0


def distal_inertia_kg_m2(masses_kg: Sequence[float], centres_m: Sequence[float],
                         lengths_m: Sequence[float], joint_x_m: float) -> float:
    """Inertia of the straight units beyond a joint, about that joint (units as uniform rods)."""
    total = 0.0
    for m, c, length in zip(masses_kg, centres_m, lengths_m, strict=True):
        total += m * ((joint_x_m - c) ** 2 + length**2 / 12.0)
    return total


def joint_elastics(units: Sequence, n_cables: int, modulus_pa: float = TPU95A_MODULUS_PA,
                   stiffness_scale: float = 1.0, damping_ratio: float = 0.5,
                   max_joint_rad_s: float = 500.0) -> list[JointElastic]:
    """Stiffness and damping of the joint at each unit's base side (all but the base unit)."""
    masses = [u.mass_kg for u in units]
    centres = [u.x_start_m + u.length_m / 2 for u in units]
    lengths = [u.length_m for u in units]
    out = []
    for i in range(len(units) - 1):
        u, nxt = units[i], units[i + 1]
        k = stiffness_scale * layer_stiffness_nm_rad(u.joint_thickness_m, nxt.depth_m, n_cables, modulus_pa)
        joint_x = u.x_start_m + u.length_m
        inertia = distal_inertia_kg_m2(masses[: i + 1], centres[: i + 1], lengths[: i + 1], joint_x)
        armature = k / max_joint_rad_s**2
        damping = 2.0 * damping_ratio * math.sqrt(k * (inertia + armature))
        out.append(JointElastic(k, damping, armature))
    return out
