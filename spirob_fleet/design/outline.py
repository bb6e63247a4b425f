"""The 2-D pattern of the straight body: unit quadrilaterals joined by the elastic layer."""

from __future__ import annotations

import numpy as np

from spirob_fleet.design.model import SpiralDesign


def profile_m(design: SpiralDesign) -> np.ndarray:
    """The +y half of the body outline, tip to base, as (x, y) points (y ≥ half the layer thickness).

    Each unit contributes its two outer corners and the two points where its side edges meet the top
    of the elastic layer; between units the outline runs along the layer, down in the V-shaped gap.
    """
    points: list[tuple[float, float]] = []
    tip_half_layer = 0.5 * design.layer_fraction * design.units[0].width_m
    half_layer_before = tip_half_layer
    for unit in design.units:
        _, b, c, d = unit.half_outline_m
        half_layer_after = 0.5 * unit.joint_thickness_m
        x0 = unit.x_start_m
        start = (x0 + b[0] * half_layer_before / b[1], half_layer_before)
        end = (x0 + d[0] + (c[0] - d[0]) * half_layer_after / c[1], half_layer_after)
        points += [start, (x0 + b[0], b[1]), (x0 + c[0], c[1]), end]
        half_layer_before = half_layer_after
    return np.array(points)


def outline_m(design: SpiralDesign) -> np.ndarray:
    """The closed outline of the whole body, counter-clockwise: −y half tip→base, +y half base→tip."""
    top = profile_m(design)
    bottom = top * np.array([1.0, -1.0])
    return np.vstack([bottom, top[::-1]])
