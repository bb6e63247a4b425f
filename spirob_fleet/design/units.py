"""The units of a SpiRob body, built by the paper's construction (Figure 1B).

Rays from the origin at steps of Δθ cut the spiral ρ = a·e^{bθ} and the central spiral ρc; the
quadrilateral between the central spiral and the inner turn, mirrored about the central axis, is one
unit. Uncurled, each unit's central-axis chord lies on one straight line: that is the printed body.
Because every unit is the previous one scaled by β = e^{bΔθ} and turned by Δθ, bending each joint by
Δθ toward the +y side packs the body back into the spiral, with the +y side inside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from spirob_fleet.design import equations as eq

HOLE_ANGLES_3_CABLES_RAD = (math.radians(90.0), math.radians(210.0), math.radians(330.0))
"""Cable hole directions of a 3-cable unit in its y-z plane, measured from +y toward +z."""


@dataclass(frozen=True, slots=True, eq=False)
class Unit:
    """One unit of the straight body, in its local frame (origin on the axis at its tip-side joint)."""

    index: int
    theta_start_rad: float
    theta_end_rad: float
    width_m: float
    depth_m: float
    length_m: float
    x_start_m: float
    half_outline_m: np.ndarray
    joint_thickness_m: float
    max_bend_rad: float
    hole_positions_m: np.ndarray
    volume_m3: float
    mass_kg: float

    @property
    def joint_x_m(self) -> float:
        """Position of its base-side joint (elastic layer) along the straight axis, from the tip."""
        return self.x_start_m + self.length_m

    def outline_m(self) -> np.ndarray:
        """The full (mirrored) outline, counter-clockwise: A, B', C' (the −y half), D, C, B."""
        a, b, c, d = self.half_outline_m
        mirror = np.array([1.0, -1.0])
        return np.array([a, b * mirror, c * mirror, d, c, b])


def _local(points: np.ndarray, origin: complex, axis: complex) -> np.ndarray:
    """Complex points of the spiral plane → (x, y) in the frame at `origin` with +x along `axis`."""
    z = (points - origin) * np.conj(axis) / abs(axis)
    return np.column_stack([z.real, z.imag])


def _polygon_area_centroid(poly: np.ndarray) -> tuple[float, float, float]:
    """Signed-area shoelace: (area, centroid x, centroid y) of a simple polygon."""
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * cross.sum()
    cx = ((x + xn) * cross).sum() / (6.0 * area)
    cy = ((y + yn) * cross).sum() / (6.0 * area)
    return abs(area), cx, cy


def _raw_quad(a_m: float, b: float, theta_s: float, dtheta: float) -> tuple[np.ndarray, float]:
    """(A, B, C, D) of the unit from θs to θs+Δθ in its straight local frame, and its chord length."""
    theta_e = theta_s + dtheta
    pc_s = eq.rho_c(a_m, b, theta_s) * np.exp(1j * theta_s)
    pc_e = eq.rho_c(a_m, b, theta_e) * np.exp(1j * theta_e)
    p_in = eq.rho(a_m, b, np.array([theta_s, theta_e])) * np.exp(1j * np.array([theta_s, theta_e]))
    axis = pc_e - pc_s
    quad = _local(np.array([pc_s, p_in[0], p_in[1], pc_e]), pc_s, axis)
    quad[0] = (0.0, 0.0)
    quad[3] = (abs(axis), 0.0)
    return quad, float(abs(axis))


def _edge_angle(p: np.ndarray, q: np.ndarray) -> float:
    return math.atan2(q[1] - p[1], q[0] - p[0])


def build_units(
    a_m: float,
    b: float,
    dtheta_rad: float,
    n_units: int,
    n_cables: int,
    layer_fraction: float,
    hole_offset_fraction: float,
    density_kg_m3: float,
) -> tuple[Unit, ...]:
    """Every unit, tip (index 0) to base, with its geometry, joint, holes, volume and mass."""
    _quad0, chord0 = _raw_quad(a_m, b, 0.0, dtheta_rad)
    beta = eq.unit_ratio(b, dtheta_rad)
    x_virtual_m = chord0 / (beta - 1.0)  # straight distance from the virtual tip (θ → −∞) to the tip
    half_depth_per_m = 0.5 * float(eq.width_m(a_m, b, 0.0)) / x_virtual_m  # the conical cut
    units = []
    x_start = 0.0
    for i in range(n_units):
        theta_s = i * dtheta_rad
        quad, chord = _raw_quad(a_m, b, theta_s, dtheta_rad)
        next_quad, _ = _raw_quad(a_m, b, theta_s + dtheta_rad, dtheta_rad)
        # bend at the base-side joint until this unit's end edge meets the next unit's start edge
        max_bend = _edge_angle(quad[3], quad[2]) - _edge_angle(next_quad[0], next_quad[1])
        width = float(eq.width_m(a_m, b, theta_s))
        half_inner = float(min(quad[1][1], quad[2][1]))
        hole_r = hole_offset_fraction * half_inner
        x_mid = 0.5 * chord
        if n_cables == 2:
            holes = np.array([[x_mid, hole_r, 0.0], [x_mid, -hole_r, 0.0]])
        else:
            holes = np.array(
                [[x_mid, hole_r * math.cos(t), hole_r * math.sin(t)] for t in HOLE_ANGLES_3_CABLES_RAD]
            )
        half_area, cx, cy = _polygon_area_centroid(quad)
        if n_cables == 2:
            # extruded pattern cut conical: depth 2·k·(x + x_v); ∫∫ depth dA = 2k·A·(x̄ + x_v)
            volume = 2.0 * half_depth_per_m * (2.0 * half_area) * (x_start + cx + x_virtual_m)
            depth = 2.0 * half_depth_per_m * (x_start + x_virtual_m)
        else:
            volume = 2.0 * math.pi * cy * half_area  # Pappus: the half outline revolved about the axis
            depth = width
        units.append(
            Unit(
                index=i,
                theta_start_rad=theta_s,
                theta_end_rad=theta_s + dtheta_rad,
                width_m=width,
                depth_m=depth,
                length_m=chord,
                x_start_m=x_start,
                half_outline_m=quad,
                joint_thickness_m=layer_fraction * float(eq.width_m(a_m, b, theta_s + dtheta_rad)),
                max_bend_rad=max_bend,
                hole_positions_m=holes,
                volume_m3=volume,
                mass_kg=volume * density_kg_m3,
            )
        )
        x_start += chord
    return tuple(units)


def half_depth_m(a_m: float, b: float, dtheta_rad: float, x_m: float | np.ndarray) -> float | np.ndarray:
    """Half the z-thickness of the conical (2-cable) body at distance x from its tip."""
    _, chord0 = _raw_quad(a_m, b, 0.0, dtheta_rad)
    x_virtual = chord0 / (eq.unit_ratio(b, dtheta_rad) - 1.0)
    return 0.5 * float(eq.width_m(a_m, b, 0.0)) * (np.asarray(x_m) + x_virtual) / x_virtual
