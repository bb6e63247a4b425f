"""Holds are timed on the device's clock: a device whose clock runs slower than the mission's holds longer."""

from __future__ import annotations

from typing import Any

from spirob_fleet.mission.engine import MissionEngine
from spirob_fleet.mission.local import LocalFleet
from tests.mission.conftest import DEVICES, mission


class HalfSpeedFleet(LocalFleet):
    """planar_arm (ideal backend) whose telemetry stamps run at half the mission's clock, as a
    simulation that only keeps up with half of real time does."""

    def state(self, device: str) -> Any:
        s = super().state(device)
        return s._replace(stamp_s=s.stamp_s / 2)  # GroupState is a named tuple (cable/models.py)


def test_a_cables_hold_lasts_its_hold_s_on_the_devices_clock() -> None:
    hold = {"type": "cables", "device": "planar_arm", "set": [{"cable": 0, "mode": "relaxed"}],
            "hold_s": 1.0}
    with HalfSpeedFleet.from_files([DEVICES / "planar_arm.yaml"], backend="ideal") as fleet:
        result = MissionEngine(mission({"type": "activate", "devices": ["planar_arm"]}, hold), fleet).run()
    assert result.outcome == "success", result.reason
    record = result.records("cables")[0]
    assert record.measured["held_device_s"] >= 1.0
    assert record.ended_s - record.started_s >= 1.9  # two seconds of the mission's clock


class LaggingFleet(LocalFleet):
    """planar_arm whose simulation runs at `speed` of the device clock (the mission's), as an agent
    whose simulation falls behind reports it: telemetry stamped on the simulation's time, and the
    device clock (`device_clock_s`) running on."""

    speed = 0.5

    def state(self, device: str) -> Any:
        s = super().state(device)
        return s._replace(stamp_s=s.stamp_s * self.speed)

    def device_clock_s(self, device: str) -> float | None:
        return self.now_s()


class FrozenFleet(LaggingFleet):
    """Its simulation's telemetry stopped at 0 s (a silent device), its device clock running on."""

    speed = 0.0


RELEASE = {"type": "cables", "device": "planar_arm", "set": [{"cable": 0, "mode": "relaxed"}], "hold_s": 0.1}
ACTIVATE_AND_WAIT = ({"type": "activate", "devices": ["planar_arm"]}, {"type": "wait", "duration_s": 2.0})


def test_a_cables_step_waits_until_the_lagging_simulation_reaches_the_moment_the_step_started() -> None:
    with LaggingFleet.from_files([DEVICES / "planar_arm.yaml"], backend="ideal") as fleet:
        result = MissionEngine(mission(*ACTIVATE_AND_WAIT, RELEASE), fleet).run()
    assert result.outcome == "success", result.reason
    record = result.records("cables")[0]
    # the step started ≥ 2 s in, with the simulation at half of that: it needs as long again to get there
    assert record.measured["device_sync_s"] >= 0.95 * record.started_s
    assert record.measured["device_sync_s"] <= 1.2 * record.started_s + 0.5


def test_a_silent_devices_clock_fails_the_step_with_why_instead_of_waiting_forever() -> None:
    with FrozenFleet.from_files([DEVICES / "planar_arm.yaml"], backend="ideal") as fleet:
        result = MissionEngine(mission(*ACTIVATE_AND_WAIT, RELEASE), fleet).run()
    assert result.outcome == "failure"
    assert "clock stood still" in result.reason
    assert "planar_arm" in result.reason


def test_a_simulation_that_cannot_catch_up_fails_after_the_longest_wait(monkeypatch) -> None:
    from spirob_fleet.mission import device_sync

    monkeypatch.setattr(device_sync, "SYNC_WALL_S", 3.0)  # the real cap is 1200 s of mission time

    class Crawling(LaggingFleet):
        speed = 0.1

    with Crawling.from_files([DEVICES / "planar_arm.yaml"], backend="ideal") as fleet:
        result = MissionEngine(mission(*ACTIVATE_AND_WAIT, RELEASE), fleet).run()
    assert result.outcome == "failure"
    assert "still" in result.reason and "behind after 3 s of waiting" in result.reason
