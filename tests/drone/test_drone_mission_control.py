"""Abort, timeout, failure and pause reach the drone: missions against the built-in vehicle sim over UDP.

Each test runs the MissionEngine on the wall clock with the drone's DroneLink (no arm: a mission of
drone steps), and checks the vehicle itself through the link: it holds, lands or returns as the
mission says, and no go-to thread outlives its step.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest

from spirob_fleet.drone.config import LinkOptions
from spirob_fleet.drone.link import DroneLink
from spirob_fleet.mission.engine import MissionEngine
from spirob_fleet.mission.local import LocalFleet
from spirob_fleet.mission.spec import MissionSpec

UP = [{"type": "drone", "action": "arm"}, {"type": "drone", "action": "takeoff", "altitude_m": 2.0}]
FAR = {"type": "drone", "name": "far away", "action": "goto", "position_ned_m": [40.0, 0.0, -2.0]}


class WallFleet(LocalFleet):
    """No cable devices; the wall clock (the vehicle sim runs in real time)."""

    realtime = True

    def __init__(self) -> None:
        super().__init__([])
        self._t0 = time.monotonic()

    def now_s(self) -> float:
        return time.monotonic() - self._t0

    def sleep(self, duration_s: float) -> None:
        time.sleep(max(0.0, duration_s))


@pytest.fixture
def link(vehicle_sim) -> Iterator[DroneLink]:
    sim = vehicle_sim("--prearm-delay", "0.2", "--gcs-failsafe", "0")
    with DroneLink(sim.url, LinkOptions(connect_timeout_s=20)) as link:
        yield link


def _engine(link: DroneLink, *steps: dict, **fields) -> MissionEngine:
    spec = MissionSpec.model_validate({"name": "t", "steps": list(steps), **fields})
    return MissionEngine(spec, WallFleet(), drones={"drone": link})


def _in_background(engine: MissionEngine) -> tuple[threading.Thread, list]:
    out: list = []
    thread = threading.Thread(target=lambda: out.append(engine.run()), daemon=True)
    thread.start()
    return thread, out


def _wait_moving(link: DroneLink, timeout_s: float = 60.0) -> None:
    assert link.wait_for(lambda s: s.speed_m_s > 1.0 and -s.position_ned_m[2] > 1.5, timeout_s) is not None


def _goto_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "drone-goto" and t.is_alive()]


def test_abort_during_a_goto_holds_the_drone_and_ends_the_goto(link: DroneLink) -> None:
    engine = _engine(link, *UP, FAR)
    thread, out = _in_background(engine)
    _wait_moving(link)
    engine.abort("operator")
    thread.join(30.0)
    result = out[0]
    assert result.outcome == "aborted"
    assert result.root.measured["drones_made_safe"] == {"drone": "hold"}
    assert _goto_threads() == []  # the go-to's call was cancelled, its thread ended
    assert [t.name for t in threading.enumerate()].count("mav-rx") == 1  # one link, one receiver
    stopped = link.wait_for(lambda s: s.speed_m_s < 0.3, 20.0)
    assert stopped is not None and stopped.mode == "guided" and stopped.armed
    time.sleep(2.0)
    assert link.state().distance_to_m(stopped.position_ned_m) < 0.5  # it holds there
    assert stopped.position_ned_m[0] < 30.0  # nowhere near the go-to's point


def test_a_step_timeout_does_the_missions_on_failure_action(link: DroneLink) -> None:
    engine = _engine(link, *UP, {**FAR, "timeout_s": 1.0}, on_failure="land")
    result = engine.run()
    assert result.outcome == "failure" and "timed out" in result.reason
    assert result.root.measured["drones_made_safe"] == {"drone": "land"}
    assert _goto_threads() == []
    assert link.wait_for(lambda s: s.mode == "land", 10.0) is not None


def test_a_failed_drone_step_does_the_missions_on_failure_action(link: DroneLink) -> None:
    # a hold within 1 mm cannot settle (the estimate wanders by centimetres): NotConfirmed, a failure
    strict = {"type": "drone", "name": "hold too tight", "action": "hold", "duration_s": 1.0,
              "tolerance_m": 0.001}
    result = _engine(link, *UP, strict, on_failure="rtl").run()
    assert result.outcome == "failure" and "hold too tight" in result.reason
    assert result.records("drone")[-1].measured["error"] == "NotConfirmed"
    assert result.root.measured["drones_made_safe"] == {"drone": "rtl"}
    assert link.wait_for(lambda s: s.mode == "rtl", 10.0) is not None


def test_pause_holds_the_drone_and_resume_finishes_the_goto(link: DroneLink) -> None:
    near = {"type": "drone", "action": "goto", "position_ned_m": [12.0, 0.0, -2.0], "tolerance_m": 0.5}
    engine = _engine(link, *UP, near)
    thread, out = _in_background(engine)
    _wait_moving(link)
    engine.pause()
    time.sleep(0.5)  # the engine holds the drone on its next tick (cancelling every wait on the link)
    held = link.wait_for(lambda s: s.speed_m_s < 0.3, 20.0)
    assert held is not None and held.position_ned_m[0] < 11.0
    time.sleep(2.0)
    assert link.state().distance_to_m(held.position_ned_m) < 0.5  # paused: it holds
    assert engine.state == "paused"
    engine.resume()
    thread.join(60.0)
    assert out[0].outcome == "success", out[0].reason
    assert link.state().distance_to_m((12.0, 0.0, -2.0)) < 0.6


def test_the_mode_step_flies_px4_through_offboard(vehicle_sim) -> None:
    sim = vehicle_sim("--autopilot", "px4", "--prearm-delay", "0.2", "--time-scale", "3",
                      "--gcs-failsafe", "0")
    with DroneLink(sim.url, LinkOptions(connect_timeout_s=20, setpoint_hz=10)) as link:
        engine = _engine(
            link,
            {"type": "drone", "action": "mode", "mode": "hold"},
            {"type": "drone", "action": "arm"},
            {"type": "drone", "action": "takeoff", "altitude_m": 3.0},
            {"type": "drone", "name": "offboard", "action": "mode", "mode": "OFFBOARD"},
            {"type": "drone", "action": "goto", "position_ned_m": [3.0, 1.0, -3.0], "tolerance_m": 0.4},
            {"type": "drone", "action": "land"},
        )
        result = engine.run()
    assert result.outcome == "success", result.reason
    offboard = next(r for r in result.records("drone") if r.name == "offboard")
    assert offboard.measured["mode"] == "guided"  # PX4 OFFBOARD is our `guided`


def test_a_mode_step_needs_its_mode() -> None:
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="needs `mode`"):
        MissionSpec.model_validate({"name": "t", "steps": [{"type": "drone", "action": "mode"}]})
