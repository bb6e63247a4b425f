"""Data of the DJI motors the paper's control terminals use (GM6020, M2006 with the C610 driver).

One table for the simulated motor models and for the CAN backend, so both speak of the same motor.
Figures are the manufacturers' published ones; `rotor_inertia_kg_m2` and `friction_nm` are
estimates (no datasheet figure) and are stated at the output shaft.
"""

from __future__ import annotations

from dataclasses import dataclass

ENCODER_TICKS = 8192
"""Rotor angle resolution of both motors' feedback frames: 0…8191 per rotor turn."""


@dataclass(frozen=True, slots=True)
class MotorSpec:
    """One motor type, at its output shaft (after the gearbox, if any)."""

    name: str
    gear_ratio: float
    torque_constant_nm_a: float
    max_current_a: float
    current_cmd_full_scale: int
    """Driver units for `max_current_a` in a current command frame (±)."""
    current_feedback_full_scale: int
    """Driver units for `max_current_a` in a feedback frame (±)."""
    max_speed_rpm: float
    """No-load speed of the output shaft."""
    rotor_inertia_kg_m2: float
    friction_nm: float
    reports_temperature: bool


GM6020 = MotorSpec(
    name="GM6020",
    gear_ratio=1.0,
    torque_constant_nm_a=0.741,
    max_current_a=3.0,
    current_cmd_full_scale=16384,
    current_feedback_full_scale=16384,
    max_speed_rpm=320.0,
    rotor_inertia_kg_m2=3.0e-4,
    friction_nm=0.02,
    reports_temperature=True,
)

M2006 = MotorSpec(
    name="M2006",
    gear_ratio=36.0,
    torque_constant_nm_a=0.18,
    max_current_a=10.0,
    current_cmd_full_scale=10000,
    current_feedback_full_scale=10000,
    max_speed_rpm=500.0,
    rotor_inertia_kg_m2=36.0**2 * 2.5e-7,
    friction_nm=0.03,
    reports_temperature=False,
)

MOTORS: dict[str, MotorSpec] = {m.name: m for m in (GM6020, M2006)}
"""Motor specs by the name used in device files."""
