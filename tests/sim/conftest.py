"""Device configs of the paper's robots for the sim tests (the same shape as devices/*.yaml)."""

from __future__ import annotations

from typing import Any

import pytest

from spirob_fleet.device_config import DeviceConfig


def planar_config(**sim: Any) -> DeviceConfig:
    """The 2-cable planar arm (fig3_planar) on two GM6020 motors."""
    limits = {"min_length_m": -0.25, "max_length_m": 0.05, "max_speed_m_s": 0.2, "max_tension_n": 100.0}
    return DeviceConfig.model_validate({
        "name": "planar_arm", "kind": "cable_group", "design": "fig3_planar", "backend": "sim",
        "backends": {"sim": sim},
        "cables": [
            {"name": "left", "motor": "GM6020", "bus_id": 1, "spool_radius_m": 0.015, "limits": limits},
            {"name": "right", "motor": "GM6020", "bus_id": 2, "spool_radius_m": 0.015, "direction": -1,
             "limits": limits},
        ],
    })


def drone_arm_config(**sim: Any) -> DeviceConfig:
    """The 3-cable 1 m arm under a drone, three M2006 motors."""
    limits = {"min_length_m": -0.2, "max_length_m": 0.05, "max_speed_m_s": 0.2, "max_tension_n": 60.0}
    return DeviceConfig.model_validate({
        "name": "drone_arm", "kind": "cable_group", "design": "drone_arm", "backend": "sim",
        "backends": {"sim": sim}, "mount": "drone", "safe_action": "relax",
        "cables": [{"name": f"c{i + 1}", "motor": "M2006", "bus_id": i + 1, "spool_radius_m": 0.01,
                    "limits": limits} for i in range(3)],
    })


def gripper_config(**sim: Any) -> DeviceConfig:
    """The 6-arm array gripper: one M2006 on all outer cables, one on all inner cables."""
    limits = {"min_length_m": -0.15, "max_length_m": 0.05, "max_speed_m_s": 0.15, "max_tension_n": 60.0}
    return DeviceConfig.model_validate({
        "name": "array_gripper", "kind": "cable_group", "design": "array_arm", "backend": "sim",
        "backends": {"sim": sim}, "mount": "rigid_arm",
        "cables": [{"name": g, "group": g, "motor": "M2006", "bus_id": i + 1, "spool_radius_m": 0.012,
                    "limits": limits} for i, g in enumerate(("outer", "inner"))],
    })


def micro_config(**sim: Any) -> DeviceConfig:
    """The pen-handle micro gripper: read-only, its cables on sliders."""
    limits = {"min_length_m": -0.02, "max_length_m": 0.005, "max_speed_m_s": 0.1, "max_tension_n": 20.0}
    return DeviceConfig.model_validate({
        "name": "micro_gripper", "kind": "cable_group", "design": "micro_gripper", "backend": "sim",
        "backends": {"sim": sim}, "read_only": True, "safe_action": "relax",
        "cables": [{"name": n, "spool_radius_m": 0.005, "limits": limits} for n in ("left", "right")],
    })


@pytest.fixture
def planar():
    """A fresh simulated planar arm, closed after the test."""
    from spirob_fleet.backends.sim import create

    group = create(planar_config())
    try:
        yield group
    finally:
        group.close()
