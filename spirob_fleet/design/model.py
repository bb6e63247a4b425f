"""`SpiralDesign`: a SpiRob fixed by its spiral (a, b), extent θ0, step Δθ and cables, with all
that follows from them (eqs. (1)–(9)) and its units."""

from __future__ import annotations

import math
from functools import cached_property
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from spirob_fleet.design import equations as eq
from spirob_fleet.design.spec import DesignSpec, solve
from spirob_fleet.design.units import Unit, build_units
from spirob_fleet.errors import DesignError

DEFAULT_LAYER_FRACTION = {2: 0.05, 3: 0.10}
"""The paper's elastic layer thickness, as a fraction of the unit width, by number of cables."""


class SpiralDesign(BaseModel):
    """A complete SpiRob design; build one with `from_spec` or from a preset."""

    model_config = ConfigDict(frozen=True, extra="forbid", ignored_types=(cached_property,))

    name: str = "custom"
    a_m: float = Field(gt=0)
    b: float = Field(gt=0)
    theta0_rad: float = Field(gt=0)
    dtheta_rad: float = Field(gt=0, le=math.pi / 2)
    n_cables: Literal[2, 3] = 2
    layer_fraction: float = Field(gt=0, lt=0.5)
    hole_offset_fraction: float = Field(0.6, gt=0, lt=1)
    density_kg_m3: float = Field(gt=0)
    fill_fraction: float = Field(0.11, gt=0, le=1)

    @model_validator(mode="after")
    def _whole_units(self) -> SpiralDesign:
        n = self.theta0_rad / self.dtheta_rad
        if abs(n - round(n)) > 1e-6 or round(n) < 2:
            raise ValueError(f"theta0_rad / dtheta_rad must be a whole number ≥ 2 of units, got {n:.4f}")
        return self

    @classmethod
    def from_spec(
        cls, spec: DesignSpec | None = None, *, name: str = "custom", **values: Any
    ) -> SpiralDesign:
        """Derive the design from any consistent set of inputs (see `DesignSpec`)."""
        spec = spec or DesignSpec(**values)
        params = solve(spec)
        layer = spec.layer_fraction or DEFAULT_LAYER_FRACTION[spec.n_cables]
        try:
            return cls(
                name=name,
                a_m=params.a_m,
                b=params.b,
                theta0_rad=params.theta0_rad,
                dtheta_rad=math.radians(spec.dtheta_deg),
                n_cables=spec.n_cables,
                layer_fraction=layer,
                hole_offset_fraction=spec.hole_offset_fraction,
                density_kg_m3=spec.density_kg_m3,
                fill_fraction=spec.fill_fraction,
            )
        except ValueError as exc:
            raise DesignError(f"the solved design is invalid: {exc}") from None

    # --- eqs. (1)–(9) -----------------------------------------------------------------------
    @property
    def a1_m(self) -> float:
        """Eq. (2): the central spiral's scale."""
        return eq.a1_m(self.a_m, self.b)

    @property
    def psi_rad(self) -> float:
        """Eq. (1): the polar tangential angle, b = cot ψ."""
        return eq.psi_rad(self.b)

    @property
    def phi_rad(self) -> float:
        """Eq. (3): the taper angle."""
        return eq.taper_rad(self.b)

    @property
    def gamma(self) -> float:
        """Eq. (8): the deformation ratio e^{2πb}."""
        return eq.deformation_ratio(self.b)

    @property
    def beta(self) -> float:
        """Eq. (9): the ratio between adjacent units e^{bΔθ}."""
        return eq.unit_ratio(self.b, self.dtheta_rad)

    @property
    def n_units(self) -> int:
        return round(self.theta0_rad / self.dtheta_rad)

    @property
    def length_m(self) -> float:
        """Eq. (5): L(0, θ0), the central spiral's length from tip to root."""
        return eq.body_length_m(self.a_m, self.b, self.theta0_rad)

    @property
    def virtual_tip_length_m(self) -> float:
        """Eq. (4) at θ = 0: L(−∞, 0), from the virtual tip to the real one along the central spiral."""
        return float(eq.length_from_virtual_tip_m(self.a_m, self.b, 0.0))

    @property
    def tip_width_m(self) -> float:
        return float(eq.width_m(self.a_m, self.b, 0.0))

    @property
    def base_width_m(self) -> float:
        """Width of the base (last) unit, δ(θ0 − Δθ)."""
        return float(eq.width_m(self.a_m, self.b, self.theta0_rad - self.dtheta_rad))

    def curvature_per_m(self, theta_rad: float) -> float:
        """Eq. (6): curvature of the packed body at θ."""
        return float(eq.curvature_per_m(self.a_m, self.b, theta_rad))

    def radius_of_curvature_m(self, s_m: float) -> float:
        """Eq. (7): r(s) = b·s, s from the virtual tip along the central spiral."""
        return float(eq.radius_of_curvature_m(self.b, s_m))

    # --- the body ---------------------------------------------------------------------------
    @cached_property
    def units(self) -> tuple[Unit, ...]:
        """The units, tip (index 0) to base."""
        return build_units(
            self.a_m, self.b, self.dtheta_rad, self.n_units, self.n_cables, self.layer_fraction,
            self.hole_offset_fraction, self.density_kg_m3 * self.fill_fraction,
        )

    @property
    def straight_length_m(self) -> float:
        """Length of the printed (straight) body: the sum of the units' chords (≈1 % under eq. (5))."""
        return sum(u.length_m for u in self.units)

    @property
    def mass_kg(self) -> float:
        """Printed mass of the units: solid volume × density × fill (layer in the gaps, holes neglected)."""
        return sum(u.mass_kg for u in self.units)

    def summary(self) -> dict[str, Any]:
        """The derived figures as a flat dict (SI units; angles also in degrees)."""
        return {
            "name": self.name,
            "n_cables": self.n_cables,
            "a_m": self.a_m,
            "b": self.b,
            "a1_m": self.a1_m,
            "psi_deg": math.degrees(self.psi_rad),
            "taper_deg": math.degrees(self.phi_rad),
            "theta0_rad": self.theta0_rad,
            "dtheta_deg": math.degrees(self.dtheta_rad),
            "n_units": self.n_units,
            "length_m": self.length_m,
            "straight_length_m": self.straight_length_m,
            "virtual_tip_length_m": self.virtual_tip_length_m,
            "tip_width_m": self.tip_width_m,
            "base_width_m": self.base_width_m,
            "gamma": self.gamma,
            "beta": self.beta,
            "layer_fraction": self.layer_fraction,
            "mass_kg": self.mass_kg,
            "tip_curvature_per_m": self.curvature_per_m(0.0),
            "base_curvature_per_m": self.curvature_per_m(self.theta0_rad),
        }
