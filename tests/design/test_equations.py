"""The spiral equations (1)–(9) against the paper's numbers and against numerical integration."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from spirob_fleet.design import equations as eq


def test_b_022_gives_taper_15_deg_and_gamma_398() -> None:
    # the paper: "when b = 0.22 (i.e., taper angle φ = 15° in this case), γ = 3.98"; it rounds φ
    assert math.degrees(eq.taper_rad(0.22)) == pytest.approx(15.0, abs=0.5)
    assert eq.deformation_ratio(0.22) == pytest.approx(3.98, abs=0.01)


def test_taper_inversion_round_trips() -> None:
    for phi_deg in (1.0, 5.0, 10.0, 15.0, 40.0, 80.0):
        b = eq.b_from_taper(math.radians(phi_deg))
        assert math.degrees(eq.taper_rad(b)) == pytest.approx(phi_deg, rel=1e-9)


@pytest.mark.parametrize("phi_deg", [0.0, -3.0, 90.0, 120.0])
def test_taper_inversion_rejects_impossible_angles(phi_deg: float) -> None:
    with pytest.raises(ValueError, match="taper angle"):
        eq.b_from_taper(math.radians(phi_deg))


@pytest.mark.parametrize("b", [0.05, 0.1718, 0.22, 0.5])
def test_taper_of_eq3_is_independent_of_theta(b: float) -> None:
    expected = eq.taper_rad(b)
    for theta in np.linspace(-3.0, 25.0, 15):
        assert eq.taper_rad_from_widths(0.004, b, float(theta)) == pytest.approx(expected, rel=1e-12)


def _central_speed(a: float, b: float):
    def speed(theta: float) -> float:
        r = eq.rho_c(a, b, theta)
        return math.hypot(r, b * r)  # √(ρc² + ρc'²), ρc' = b·ρc

    return speed


@pytest.mark.parametrize(("a", "b", "theta0"), [(0.005, 0.1718, 4 * math.pi), (0.0015, 0.148, 22.0)])
def test_eq5_matches_numerical_integration(a: float, b: float, theta0: float) -> None:
    numeric, _ = quad(_central_speed(a, b), 0.0, theta0, epsabs=0, epsrel=1e-12, limit=200)
    assert eq.body_length_m(a, b, theta0) == pytest.approx(numeric, rel=1e-9)


def test_eq4_matches_numerical_integration_from_the_virtual_tip() -> None:
    a, b, theta = 0.005, 0.22, 3.0
    numeric, _ = quad(_central_speed(a, b), -np.inf, theta, epsabs=0, epsrel=1e-12)
    assert eq.length_from_virtual_tip_m(a, b, theta) == pytest.approx(numeric, rel=1e-9)


def test_eq6_curvature_matches_the_curve_and_eq7_radius_is_b_times_s() -> None:
    a, b = 0.005, 0.1718
    for theta in np.linspace(0.0, 4 * math.pi, 9):
        # curvature of the planar curve (x(θ), y(θ)) by its derivatives, computed independently
        h = 1e-4
        steps = (theta - h, theta, theta + h)
        pts = [eq.rho_c(a, b, t) * np.array([math.cos(t), math.sin(t)]) for t in steps]
        d1 = (pts[2] - pts[0]) / (2 * h)
        d2 = (pts[2] - 2 * pts[1] + pts[0]) / h**2
        kappa = abs(d1[0] * d2[1] - d1[1] * d2[0]) / np.linalg.norm(d1) ** 3
        assert eq.curvature_per_m(a, b, theta) == pytest.approx(kappa, rel=1e-5)
        s = eq.length_from_virtual_tip_m(a, b, theta)
        assert 1.0 / kappa == pytest.approx(eq.radius_of_curvature_m(b, s), rel=1e-5)


def test_eq8_deformation_ratio_is_independent_of_the_span() -> None:
    a, b = 0.004, 0.22

    def arc(t1: float, t2: float) -> float:
        return quad(lambda t: math.hypot(eq.rho(a, b, t), b * eq.rho(a, b, t)), t1, t2, epsrel=1e-12)[0]

    for t1, t2 in ((0.0, 1.0), (2.0, 7.5), (-1.0, 0.3)):
        ratio = arc(t1 + 2 * math.pi, t2 + 2 * math.pi) / arc(t1, t2)
        assert ratio == pytest.approx(eq.deformation_ratio(b), rel=1e-9)


def test_eq9_unit_ratio_is_the_width_ratio() -> None:
    a, b, dtheta = 0.003, 0.1718, math.radians(30)
    for theta in (0.0, 1.0, 10.0):
        ratio = eq.width_m(a, b, theta + dtheta) / eq.width_m(a, b, theta)
        assert ratio == pytest.approx(eq.unit_ratio(b, dtheta), rel=1e-12)
