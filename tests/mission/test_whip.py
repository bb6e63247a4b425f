"""Whip and curl on the 1 m 3-cable arm in MuJoCo (LocalFleet, simulated time), through the engine."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from spirob_fleet.mission.engine import MissionEngine
from spirob_fleet.mission.local import LocalFleet
from tests.mission.conftest import mission

DEVICES = Path(__file__).resolve().parents[2] / "devices"
POLE = {"kind": "cylinder", "name": "pole", "diameter_m": 0.03, "height_m": 0.3, "fixed": True,
        "position_m": [0.14, 0.0, 0.4], "quat_wxyz": [0.7071068, 0.7071068, 0.0, 0.0]}
"""A fixed horizontal bar (a handle) on the side the whip throws the arm to (away from cable c1)."""


class WatchedFleet(LocalFleet):
    """The local fleet, sampling the simulated arm's tip after every tick (ground truth for the test)."""

    def __init__(self, *args, **kwargs) -> None:
        self.tips: list[tuple[float, np.ndarray]] = []
        super().__init__(*args, **kwargs)

    def sleep(self, duration_s: float) -> None:
        super().sleep(duration_s)
        backend = self.backends.get("drone_arm")
        if backend is not None:
            self.tips.append((self.now_s(), backend.body_points()[0].copy()))


@pytest.fixture
def fleet() -> Iterator[WatchedFleet]:
    from spirob_fleet.device_config import load_device_file

    with WatchedFleet([load_device_file(DEVICES / "drone_arm.yaml")]) as f:
        yield f


def whip(**fields) -> dict:
    return {"type": "whip_curl", "device": "drone_arm", "whip_cable": "c1", "curl_cables": ["c2", "c3"],
            **fields}


def test_whip_throws_the_arm_out_and_the_curl_rolls_it_up(fleet: WatchedFleet) -> None:
    result = MissionEngine(mission({"type": "activate", "devices": ["drone_arm"]}, whip()), fleet).run()
    assert result.outcome == "success", result.reason
    m = result.records("whip_curl")[0].measured
    assert set(m["phase_s"]) == {"pull", "release", "curl"}
    assert m["whip_pulled_m"] > 0.03  # the sawtooth's ramp pulled the cable in
    assert m["whip_peak_tension_n"] > 5.0
    assert m["curl_tension_n"]["c2"] == pytest.approx(30.0, rel=0.1)
    assert m["curl_tension_n"]["c3"] == pytest.approx(30.0, rel=0.1)
    assert m["curl_length_m"]["c2"] < -0.02  # the curl cables wound in

    t = np.array([s for s, _ in fleet.tips])
    tips = np.array([p for _, p in fleet.tips])
    start = tips[0]
    assert start[2] < 0.1  # hanging: the tip near the floor, 1 m under the mount
    pull_end = t[0] + m["phase_s"]["pull"]
    pulled = tips[t <= pull_end][-1]
    assert pulled[0] < start[0] - 0.05  # curled towards c1 (its side is −x in the hanging scene)
    after = tips[t > pull_end]
    assert after[:, 0].max() > start[0] + 0.1  # whipped out past the vertical to the other side
    speeds = np.linalg.norm(np.diff(tips, axis=0), axis=1) / np.diff(t)
    assert speeds.max() > 1.0  # m/s: a whip, not a slow bend
    assert tips[-1][2] > start[2] + 0.4  # curled up: the tip rose towards the mount
    assert "held" not in m  # no target: nothing to check


def test_a_target_out_of_reach_is_not_held(fleet: WatchedFleet) -> None:
    far = {**POLE, "name": "far", "position_m": [-0.9, 0.6, 0.6]}
    spec = mission({"type": "activate", "devices": ["drone_arm"]}, whip(target={"object": "far"}),
                   scene={"drone_arm": [far]})
    result = MissionEngine(spec, fleet).run()
    record = result.records("whip_curl")[0]
    assert result.outcome == "failure"
    assert record.measured["held"] is False and "not held" in record.message
    assert record.measured["target_start_m"] == pytest.approx([-0.9, 0.6, 0.6], abs=0.01)  # where it was
    base, tip = record.measured["arm_base_start_m"], record.measured["arm_tip_start_m"]
    assert base[2] - tip[2] > 0.85  # the arm (0.9 m between its end joints) hung straight when the whip began


def test_whip_and_curl_cables_must_differ(fleet: WatchedFleet) -> None:
    spec = mission({"type": "activate", "devices": ["drone_arm"]}, whip(curl_cables=["c1", "c2"]))
    result = MissionEngine(spec, fleet).run()
    assert result.outcome == "failure"
    assert "must be distinct" in result.records("whip_curl")[0].message
