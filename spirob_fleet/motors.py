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
    gear_ratio=1.0,  # direct drive (RoboMaster GM6020 User Guide V1.0 2018.12, "Specifications")
    torque_constant_nm_a=0.741,  # 741 mN·m/A (ibid.)
    max_current_a=3.0,  # current command −16384…16384 ↔ −3…3 A (ibid., "CAN protocol")
    current_cmd_full_scale=16384,  # ibid.
    current_feedback_full_scale=16384,  # ibid.
    max_speed_rpm=320.0,  # no-load speed at 24 V (ibid.)
    rotor_inertia_kg_m2=3.0e-4,  # estimate: no datasheet figure (outer rotor ~0.2 kg at ~40 mm radius)
    friction_nm=0.02,  # estimate: no datasheet figure (no-load current × K_t is of this order)
    reports_temperature=True,  # feedback byte 6 (ibid.)
)

M2006 = MotorSpec(
    name="M2006",
    gear_ratio=36.0,  # M2006 P36: 36:1 planetary gearbox (DJI RoboMaster M2006 P36 specifications)
    torque_constant_nm_a=0.18,  # 0.18 N·m/A at the output shaft (ibid.)
    max_current_a=10.0,  # C610 max continuous current 10 A (RoboMaster C610 User Guide, "Specifications")
    current_cmd_full_scale=10000,  # −10000…10000 ↔ −10…10 A (C610 User Guide, "CAN protocol")
    current_feedback_full_scale=10000,  # ibid.
    max_speed_rpm=500.0,  # no-load output speed at 24 V (M2006 P36 specifications)
    rotor_inertia_kg_m2=36.0**2 * 2.5e-7,  # estimate: ~2.5e-7 kg·m² rotor, reflected through 36:1
    friction_nm=0.03,  # estimate at the output: gearbox losses, no datasheet figure
    reports_temperature=False,  # the C610 feedback carries no temperature (C610 User Guide)
)

MOTORS: dict[str, MotorSpec] = {m.name: m for m in (GM6020, M2006)}
"""Motor specs by the name used in device files."""
