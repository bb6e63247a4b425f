"""The logarithmic-spiral equations of the paper, eqs. (1)–(9), as plain functions of (a, b, θ).

Lengths are in metres, angles in radians. Each function names its equation.
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi


def rho(a_m: float, b: float, theta_rad: float | np.ndarray) -> float | np.ndarray:
    """Eq. (1): the spiral ρ(θ) = a·e^{bθ}."""
    return a_m * np.exp(b * theta_rad)


def psi_rad(b: float) -> float:
    """Eq. (1): b = cot ψ, ψ the constant angle between tangent and radius."""
    return math.atan2(1.0, b)


def a1_m(a_m: float, b: float) -> float:
    """Eq. (2): scale of the central spiral ρc = a1·e^{bθ}, a1 = a/2·(e^{2πb} + 1)."""
    return 0.5 * a_m * (math.exp(TWO_PI * b) + 1.0)


def rho_c(a_m: float, b: float, theta_rad: float | np.ndarray) -> float | np.ndarray:
    """Eq. (2): the central spiral, midway between ρ(θ) and ρ(θ + 2π)."""
    return a1_m(a_m, b) * np.exp(b * theta_rad)


def width_m(a_m: float, b: float, theta_rad: float | np.ndarray) -> float | np.ndarray:
    """Below eq. (3): the body width δ(θ) = a·e^{b(θ+2π)} − a·e^{bθ}."""
    return a_m * (math.exp(TWO_PI * b) - 1.0) * np.exp(b * theta_rad)


def taper_rad(b: float) -> float:
    """Eq. (3): the taper angle φ = 2·atan(b(e^{2πb} − 1) / (√(b²+1)(e^{2πb} + 1))), independent of θ."""
    g = math.exp(TWO_PI * b)
    return 2.0 * math.atan(b * (g - 1.0) / (math.sqrt(b * b + 1.0) * (g + 1.0)))


def taper_rad_from_widths(a_m: float, b: float, theta_rad: float) -> float:
    """Eq. (3), left-hand form: φ = 2·atan(δ(θ)/2 / L(−∞, θ)); used to check independence of θ."""
    return 2.0 * math.atan(0.5 * width_m(a_m, b, theta_rad) / length_from_virtual_tip_m(a_m, b, theta_rad))


def length_from_virtual_tip_m(a_m: float, b: float, theta_rad: float | np.ndarray) -> float | np.ndarray:
    """Eq. (4): L(−∞, θ) = ρc(θ)/cos ψ, the central spiral's length from the virtual tip."""
    return rho_c(a_m, b, theta_rad) / math.cos(psi_rad(b))


def body_length_m(a_m: float, b: float, theta0_rad: float) -> float:
    """Eq. (5): L(0, θ0) = √(b²+1)·a1/b·(e^{bθ0} − 1), the central-axis length from tip to root."""
    return math.sqrt(b * b + 1.0) * a1_m(a_m, b) / b * (math.exp(b * theta0_rad) - 1.0)


def curvature_per_m(a_m: float, b: float, theta_rad: float | np.ndarray) -> float | np.ndarray:
    """Eq. (6): κ(θ) = sin ψ / ρc(θ) = 2 e^{−bθ} / (a(e^{2πb}+1)√(b²+1)) when packed."""
    return 2.0 * np.exp(-b * theta_rad) / (a_m * (math.exp(TWO_PI * b) + 1.0) * math.sqrt(b * b + 1.0))


def radius_of_curvature_m(b: float, s_m: float | np.ndarray) -> float | np.ndarray:
    """Eq. (7): r(s) = b·s, s measured along the central spiral from the virtual tip."""
    return b * s_m


def deformation_ratio(b: float) -> float:
    """Eq. (8): γ = e^{2πb}, the surface-length ratio between the two opposite packed states."""
    return math.exp(TWO_PI * b)


def unit_ratio(b: float, dtheta_rad: float) -> float:
    """Eq. (9): β = δ(θ+Δθ)/δ(θ) = e^{bΔθ}, the scale between adjacent units."""
    return math.exp(b * dtheta_rad)


def b_from_taper(phi_rad: float) -> float:
    """Invert eq. (3) numerically: the growth b that gives taper φ (φ strictly between 0 and 90°)."""
    if not 0.0 < phi_rad < math.pi / 2:
        raise ValueError(f"taper angle must lie in (0°, 90°), got {math.degrees(phi_rad):g}°")
    low, high = 1e-9, 50.0
    for _ in range(200):  # taper_rad is monotonic in b: bisection is exact enough and never diverges
        mid = 0.5 * (low + high)
        if taper_rad(mid) < phi_rad:
            low = mid
        else:
            high = mid
    return 0.5 * (low + high)
