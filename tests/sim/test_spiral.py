"""Pulling one cable packs the 2-cable arm into the design's logarithmic spiral; relaxing uncurls it.

Checked against the paper: the fitted b of ρ = a·e^{bθ} on the simulated central axis within 10 % of
the design's b (eq. 1), and the radius of curvature along the body within 10 % of r(s) = b·s (eq. 7).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from spirob_fleet.cable import CableCommand, CableMode
from spirob_fleet.sim.spiral_fit import circumradii_m, fit_log_spiral

TOLERANCE = 0.10


def _run(group, until_s: float, step_s: float = 0.05):
    t = group.world.time_s
    state = None
    while t < until_s - 1e-9:
        t += step_s
        state = group.poll(t)
    return state


def test_pulling_one_cable_packs_a_log_spiral_and_relaxing_uncurls_it(planar):
    design = planar.design
    planar.poll(0.0)
    planar.activate()
    planar.command([CableCommand(cable="left", mode=CableMode.FORCE, setpoint=100.0),
                    CableCommand(cable="right", mode=CableMode.RELAXED)])
    state = _run(planar, 2.0)
    assert state.cables[0].length_m < -0.1  # the left cable was pulled in
    points = planar.body_points()
    fit = fit_log_spiral(points[:, :2])
    error_b = abs(fit.b - design.b) / design.b
    print(f"\nfitted b = {fit.b:.4f}, design b = {design.b:.4f} ({error_b:+.2%}); "
          f"{fit.turns:.2f} turns, rms ln-residual {fit.rms_log_residual:.4f}")
    assert error_b < TOLERANCE
    # radius of curvature at each inner joint against r(s) = b·s, s from the virtual tip (eq. 4)
    radii = circumradii_m(points[:, :2])
    theta = np.array([u.theta_start_rad for u in design.units])
    s = design.a1_m * np.exp(design.b * theta) / math.cos(design.psi_rad)
    expected = design.b * s[1:-1]
    rel = radii / expected - 1.0
    print(f"radius of curvature vs b·s: worst {np.abs(rel).max():.2%} "
          f"(tip {radii[0] * 1000:.1f} mm vs {expected[0] * 1000:.1f}; "
          f"base {radii[-1] * 1000:.1f} vs {expected[-1] * 1000:.1f})")
    assert np.all(np.abs(rel) < TOLERANCE)

    planar.command([CableCommand(cable="left", mode=CableMode.RELAXED),
                    CableCommand(cable="right", mode=CableMode.RELAXED)])
    _run(planar, 6.0)
    points = planar.body_points()
    bend = np.degrees(np.abs(planar.world.data.qpos[: design.n_units - 1]))
    tip_offset = float(np.hypot(*(points[0, :2] - [design.straight_length_m, 0.0])))
    print(f"relaxed: largest joint bend {bend.max():.2f}°, tip {tip_offset * 1000:.1f} mm from straight")
    assert bend.max() < 3.0
    assert tip_offset < 0.02 * design.straight_length_m


def test_fit_recovers_a_known_spiral_and_refuses_a_straight_line():
    theta = np.linspace(0.0, 4 * np.pi, 30)
    rho = 0.01 * np.exp(0.2 * theta)
    centre = np.array([0.3, -0.1])
    points = centre + np.column_stack([rho * np.cos(theta + 1.0), rho * np.sin(theta + 1.0)])
    fit = fit_log_spiral(points[::-1][::-1])
    assert fit.b == pytest.approx(0.2, rel=1e-4)
    assert fit.centre_m == pytest.approx(tuple(centre), abs=1e-5)
    with pytest.raises(ValueError, match="wind"):
        fit_log_spiral(np.column_stack([np.linspace(0, 1, 20), np.zeros(20)]))
