"""From any consistent set of design inputs to the spiral's (a, b, θ0).

A `DesignSpec` holds what the user gives: the growth as `b` or the taper φ; the scale as `a` or the
tip width δ(0); the extent as θ0, the body length L (eq. 5), the base width or the number of units.
Exactly three independent values fix the spiral; more are allowed when they agree. The number of
units must be whole, so θ0 = n·Δθ; when the given values imply a fractional n, n is rounded and the
other values are met as closely as possible (the residuals are reported, and must stay within
`AGREEMENT_TOLERANCE`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.optimize import least_squares

from spirob_fleet.design import equations as eq
from spirob_fleet.errors import DesignError

AGREEMENT_TOLERANCE = 0.03
"""Largest relative mismatch accepted between a given value and the design that meets the others."""

TPU_95A_DENSITY_KG_M3 = 1210.0
"""eTPU-95A (the paper's filament), solid; printed parts are lighter by their infill."""


class DesignSpec(BaseModel):
    """What a user gives to design a SpiRob; `SpiralDesign.from_spec` derives the rest."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    b: float | None = Field(None, description="growth b of ρ = a·e^{bθ}")
    taper_deg: float | None = Field(None, description="taper angle φ of eq. (3), degrees")
    a_m: float | None = Field(None, description="scale a of ρ = a·e^{bθ}")
    tip_width_m: float | None = Field(None, description="δ(0), the width of the tip unit")
    theta0_rad: float | None = Field(None, description="angle of the root")
    length_m: float | None = Field(None, description="L(0, θ0) of eq. (5)")
    base_width_m: float | None = Field(None, description="width of the base (last) unit, δ(θ0 − Δθ)")
    n_units: int | None = Field(None, description="number of units")
    dtheta_deg: float = Field(30.0, description="discretisation step Δθ, degrees, in (0, 90]")
    n_cables: Literal[2, 3] = 2
    layer_fraction: float | None = Field(
        None, description="elastic layer thickness / unit width; default 5 % (2 cables) or 10 % (3)"
    )
    hole_offset_fraction: float = Field(0.6, description="cable hole distance from the axis / half width")
    density_kg_m3: float = TPU_95A_DENSITY_KG_M3
    fill_fraction: float = Field(
        0.11,
        description="printed mass / solid mass; 0.11 makes fig2d_taper15 weigh the paper's 38.4 g (Fig. 2G)",
    )
    branch: Literal["steep", "flat"] | None = Field(
        None,
        description="when the values admit two spirals (e.g. L, n_units and tip width), take the steeper "
        "(larger b) or the flatter one",
    )


@dataclass(frozen=True, slots=True)
class SpiralParameters:
    """The solved spiral and how closely each given value is met (relative residuals)."""

    a_m: float
    b: float
    theta0_rad: float
    n_units: int
    residuals: dict[str, float]


def _check_ranges(spec: DesignSpec) -> None:
    """Reject values that no spiral can have, naming them."""
    problems = []
    if not 0.0 < spec.dtheta_deg <= 90.0:
        problems.append(f"dtheta_deg={spec.dtheta_deg:g} (must be in (0, 90])")
    if spec.b is not None and not spec.b > 0:
        problems.append(f"b={spec.b:g} (must be > 0: b ≤ 0 is no growing spiral)")
    if spec.taper_deg is not None and not 0.0 < spec.taper_deg < 90.0:
        problems.append(f"taper_deg={spec.taper_deg:g} (must be in (0, 90))")
    for name in ("a_m", "tip_width_m", "theta0_rad", "length_m", "base_width_m"):
        value = getattr(spec, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            problems.append(f"{name}={value:g} (must be > 0)")
    if spec.n_units is not None and spec.n_units < 2:
        problems.append(f"n_units={spec.n_units} (a SpiRob has at least 2 units)")
    if spec.layer_fraction is not None and not 0.0 < spec.layer_fraction < 0.5:
        problems.append(f"layer_fraction={spec.layer_fraction:g} (must be in (0, 0.5))")
    if not 0.0 < spec.hole_offset_fraction < 1.0:
        problems.append(f"hole_offset_fraction={spec.hole_offset_fraction:g} (must be in (0, 1))")
    if not spec.density_kg_m3 > 0:
        problems.append(f"density_kg_m3={spec.density_kg_m3:g} (must be > 0)")
    if not 0.0 < spec.fill_fraction <= 1.0:
        problems.append(f"fill_fraction={spec.fill_fraction:g} (must be in (0, 1])")
    if (
        spec.tip_width_m is not None
        and spec.base_width_m is not None
        and spec.tip_width_m >= spec.base_width_m
    ):
        problems.append(
            f"tip_width_m={spec.tip_width_m:g} ≥ base_width_m={spec.base_width_m:g} "
            "(a SpiRob widens from tip to base)"
        )
    if problems:
        raise DesignError("impossible design input: " + "; ".join(problems))


def _constraints(spec: DesignSpec, dtheta: float) -> dict[str, tuple[float, Callable[..., float]]]:
    """Each given value with the function of (a, b, θ0) that must equal it."""
    given: dict[str, tuple[float, Callable[..., float]]] = {}

    def add(name: str, value: float | None, fn: Callable[..., float]) -> None:
        if value is not None:
            given[name] = (float(value), fn)

    add("b", spec.b, lambda a, b, t: b)
    add("taper_deg", spec.taper_deg, lambda a, b, t: math.degrees(eq.taper_rad(b)))
    add("a_m", spec.a_m, lambda a, b, t: a)
    add("tip_width_m", spec.tip_width_m, lambda a, b, t: float(eq.width_m(a, b, 0.0)))
    add("theta0_rad", spec.theta0_rad, lambda a, b, t: t)
    add("n_units", spec.n_units, lambda a, b, t: t / dtheta)
    add("length_m", spec.length_m, lambda a, b, t: eq.body_length_m(a, b, t))
    add("base_width_m", spec.base_width_m, lambda a, b, t: float(eq.width_m(a, b, t - dtheta)))
    return given


def _fit(given, unknown_theta0: float | None, branch: str | None = None):
    """Least squares on log-residuals over (ln a, ln b[, θ0]) from several starts.

    Returns (a, b, θ0, result) of the best fit, and raises DesignError when two clearly different
    spirals meet every given value (e.g. L, n and δ(0) admit a flat and a steep spiral).
    """

    def unpack(x: np.ndarray) -> tuple[float, float, float]:
        theta0 = x[2] if unknown_theta0 is None else unknown_theta0
        return math.exp(x[0]), math.exp(x[1]), float(theta0)

    def residuals(x: np.ndarray) -> np.ndarray:
        a, b, t = unpack(x)
        return np.array([math.log(max(fn(a, b, t), 1e-300) / value) for value, fn in given.values()])

    fits = []
    for b0 in (0.01, 0.03, 0.08, 0.2, 0.5, 1.5):
        x0 = [math.log(0.005), math.log(b0)] + ([4 * math.pi] if unknown_theta0 is None else [])
        lower = [-60.0, math.log(1e-4)] + ([1e-3] if unknown_theta0 is None else [])
        upper = [5.0, math.log(20.0)] + ([2000.0] if unknown_theta0 is None else [])
        try:
            result = least_squares(residuals, x0, bounds=(lower, upper), xtol=1e-14, ftol=1e-14, gtol=1e-14)
        except (ValueError, OverflowError):
            continue
        fits.append(result)
    if not fits:
        raise DesignError("no spiral meets the given values", hint="check the values' orders of magnitude")
    best = min(fits, key=lambda r: r.cost)
    exact = sorted((r for r in fits if r.cost < 1e-12), key=lambda r: r.x[1])
    roots = [math.exp(r.x[1]) for r in exact]
    distinct = [b for i, b in enumerate(roots) if i == 0 or b > roots[i - 1] * 1.01]
    if len(distinct) > 1 and branch is not None:
        best = exact[-1] if branch == "steep" else exact[0]
    elif len(distinct) > 1:
        tapers = ", ".join(f"b={b:.4g} (taper {math.degrees(eq.taper_rad(b)):.2f}°)" for b in distinct)
        raise DesignError(
            f"ambiguous design: {', '.join(given)} are met by more than one spiral: {tapers}",
            hint="also give b or taper_deg, or branch: steep|flat, to choose one",
        )
    a, b, t = unpack(best.x)
    return a, b, t, best


def solve(spec: DesignSpec) -> SpiralParameters:
    """Solve the spec for (a, b, θ0, n_units); DesignError if it is impossible, short or contradictory."""
    _check_ranges(spec)
    dtheta = math.radians(spec.dtheta_deg)
    given = _constraints(spec, dtheta)
    if len(given) < 3:
        raise DesignError(
            f"under-determined design: only {', '.join(given) or 'nothing'} given",
            hint="give three of: b or taper_deg; a_m or tip_width_m; theta0_rad, length_m, "
            "base_width_m or n_units",
        )
    if spec.n_units is not None:
        theta0 = spec.n_units * dtheta
    else:
        _, _, theta0_free, free = _fit(given, None, spec.branch)
        rank = np.linalg.matrix_rank(free.jac, tol=1e-7 * max(1.0, float(np.abs(free.jac).max())))
        if rank < 3:
            raise DesignError(
                f"under-determined design: {', '.join(given)} do not fix the spiral's growth, scale and "
                "extent independently",
                hint="give three independent values: growth (b/taper_deg), scale (a_m/tip_width_m), "
                "extent (theta0_rad/length_m/base_width_m/n_units)",
            )
        theta0 = max(1, round(theta0_free / dtheta)) * dtheta
    a, b, _, fixed = _fit(given, theta0, spec.branch)
    if spec.n_units is not None:
        rank = np.linalg.matrix_rank(fixed.jac, tol=1e-7 * max(1.0, float(np.abs(fixed.jac).max())))
        if rank < 2:
            raise DesignError(
                f"under-determined design: {', '.join(given)} do not fix both growth and scale",
                hint="add b/taper_deg or a_m/tip_width_m",
            )
    residuals = {
        name: fn(a, b, theta0) / value - 1.0 for name, (value, fn) in given.items()
    }
    off = {k: r for k, r in residuals.items() if abs(r) > AGREEMENT_TOLERANCE}
    if off:
        detail = "; ".join(
            f"{k}: given {given[k][0]:.6g}, best design gives {given[k][1](a, b, theta0):.6g}" for k in off
        )
        raise DesignError(
            f"the given values disagree (beyond {AGREEMENT_TOLERANCE:.0%}): {detail}",
            hint="drop one of the conflicting values, or make them consistent",
        )
    n_units = round(theta0 / dtheta)
    return SpiralParameters(a_m=a, b=b, theta0_rad=theta0, n_units=n_units, residuals=residuals)
