"""The sweep grasp of a free object on the MuJoCo planar arm (LocalFleet, simulated time)."""

from __future__ import annotations

import math
from typing import Any

import pytest

from spirob_fleet.mission.calibration import CalibrationStore
from spirob_fleet.mission.engine import MissionEngine
from spirob_fleet.mission.strategies.sweep import EMPTY_MARGIN_M, SWEEP_SPEED_M_S
from tests.mission.conftest import DEVICES, LoggingFleet, mission

ARM = "planar_arm"
SWEEP = {"type": "sweep_grasp", "device": ARM, "timeout_s": 30}


def run(steps: list[dict], scene: list[dict] | None, store: CalibrationStore) -> tuple[Any, LoggingFleet]:
    spec = mission(
        {"type": "activate", "devices": [ARM]}, *steps, **({"scene": {ARM: scene}} if scene else {})
    )
    fleet = LoggingFleet.from_files([DEVICES / "planar_arm.yaml"])
    try:
        result = MissionEngine(spec, fleet, calibration=store.get).run()
    finally:
        fleet.close()
    return result, fleet


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory) -> CalibrationStore:
    """calibrate_contact with one run: its empty grasp (what the sweep compares with) into a fresh store."""
    store = CalibrationStore(tmp_path_factory.mktemp("calibration"))
    step = {"type": "calibrate_contact", "device": ARM, "runs": 1, "f1_values_n": [15.0], "margin": 1.02}
    result, _ = run([step], None, store)
    assert result.outcome == "success", result.reason
    assert store.get(ARM)["empty_grasp_tension_n"] == 30.0
    return store


def box(p_m: float, alpha_deg: float) -> dict:
    """A free 60 mm pine box (180 g, 500 kg/m³) resting on the table at (p, α), at the table's friction."""
    a = math.radians(alpha_deg)
    return {"kind": "box", "name": "block", "size_m": [0.06, 0.06, 0.1], "mass_kg": 0.18, "friction": 0.3,
            "position_m": [p_m * math.cos(a), p_m * math.sin(a), 0.05], "fixed": False}


BOX_POSITIONS = ((0.20, 20.0), (0.25, 16.0), (0.27, 25.0), (0.30, 15.0), (0.22, 32.0))
"""(p m, α deg) spread over the mapped graspable area of 50–100 mm objects (benchmarks/graspable_area.py)."""


@pytest.fixture(scope="module")
def sweeps(calibrated) -> list[tuple[Any, LoggingFleet]]:
    step = {**SWEEP, "target": {"object": "block"}}
    return [run([step], [box(p, a)], calibrated) for p, a in BOX_POSITIONS]


def test_a_free_box_beside_the_arm_is_swept_in_and_held_in_at_least_4_of_5_positions(sweeps) -> None:
    """A sweep is one chaotic contact history: a rate, and every success held by the scene and the
    cables (the reaching cable stopped short of the empty grasp by more than the margin)."""
    records = [r.records("sweep_grasp")[0] for r, _ in sweeps]
    held = [rec for rec in records if rec.status == "success"]
    assert len(held) >= 4, [rec.message for rec in records]
    for rec in held:
        m = rec.measured
        assert m["grasp_held"] is True and m["hold_drift_m"] <= 0.01
        assert m["short_of_empty_m"] > EMPTY_MARGIN_M
        assert m["sweep_reach_length_m"] > m["empty_grasp_length_m"] + EMPTY_MARGIN_M


def test_the_sweep_relaxes_then_curls_at_the_calibration_speed_then_holds_at_its_tension(sweeps) -> None:
    result, fleet = next(s for s in sweeps if s[0].outcome == "success")
    m = result.records("sweep_grasp")[0].measured
    assert [p["phase"] for p in m["phases"]] == ["relax", "sweeping", "holding"]
    sent = [(c["cable"], c["mode"], c["setpoint"]) for _, c in fleet.sent]
    commands = [sent[i : i + 2] for i in range(0, len(sent), 2)]  # each phase sends both cables at once
    # (hold = cable 0, reach = cable 1: the step's defaults)
    assert commands == [
        [(0, "relaxed", 0.0), (1, "relaxed", 0.0)],
        [(0, "relaxed", 0.0), (1, "speed", -SWEEP_SPEED_M_S)],
        [(0, "relaxed", 0.0), (1, "force", 30.0)],
    ], sent


def test_with_nothing_beside_the_arm_the_cables_say_nothing_was_swept_in(calibrated) -> None:
    """As on hardware (no scene to ask): the curl of nothing ends where the calibration's empty grasp did."""
    result, _ = run([{**SWEEP, "target": {"p_m": 0.25, "alpha_rad": 0.3}}], None, calibrated)
    rec = result.records("sweep_grasp")[0]
    assert result.outcome == "failure" and "grasp_held" not in rec.measured
    assert "nothing swept in" in rec.message
    assert abs(rec.measured["short_of_empty_m"]) <= EMPTY_MARGIN_M


def test_without_a_calibrated_empty_grasp_the_sweep_refuses_to_start(tmp_path) -> None:
    empty_store = CalibrationStore(tmp_path)
    result, fleet = run([{**SWEEP, "target": {"object": "block"}}], [box(0.25, 16.0)], empty_store)
    rec = result.records("sweep_grasp")[0]
    assert result.outcome == "failure" and rec.measured["error"] == "EmptyGraspMissing"
    assert "no calibrated empty grasp" in rec.message and rec.duration_s < 0.1
    assert not [c for _, c in fleet.sent if c["mode"] == "speed"]  # nothing moved
