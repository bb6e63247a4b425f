"""Abort, timeout, failure and pause reach the drone: missions against the built-in vehicle sim over UDP,
through the drone's agent.

Each test runs the MissionEngine on the wall clock (no arm: a mission of drone steps) with the drone
as the mission sees it on the fleet, a RemoteDrone: every action is a command to the drone's agent,
which holds the one DroneLink to the vehicle. The vehicle itself is checked through the agent's link:
it holds, lands or returns as the mission says, no go-to outlives its step, one link thread.
"""

from __future__ import annotations

import threading
import time

import pytest

from spirob_fleet.mission.engine import MissionEngine
from spirob_fleet.mission.local import LocalFleet
from spirob_fleet.mission.spec import MissionSpec
from tests.readiness import wait_for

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
def fleet(drone_fleet):
    return drone_fleet()


def _engine(fleet, *steps: dict, **fields) -> MissionEngine:
    spec = MissionSpec.model_validate({"name": "t", "steps": list(steps), **fields})
    return MissionEngine(spec, WallFleet(), drones={"drone": fleet.drone})


def _in_background(engine: MissionEngine) -> tuple[threading.Thread, list]:
    out: list = []
    thread = threading.Thread(target=lambda: out.append(engine.run()), daemon=True)
    thread.start()
    return thread, out


def _wait_moving(fleet, timeout_s: float = 60.0) -> None:
    """Until the drone flies the go-to north (> 1 m/s, 0.5 m out): the take-off's climb is as fast, and
    a pause or an abort then would land in the take-off, not in the go-to the test is about."""
    def flying_north(s) -> bool:
        return s.speed_m_s > 1.0 and s.position_ned_m[0] > 0.5 and -s.position_ned_m[2] > 1.5

    assert fleet.watch(flying_north, timeout_s) is not None  # the go-to starting cancels waits too


def _goto_threads() -> list[threading.Thread]:
    """The mission's go-to step thread and the agent's go-to action thread, while alive."""
    names = ("drone-goto", "drone-action-goto")
    return [t for t in threading.enumerate() if t.name in names and t.is_alive()]


def _link_threads() -> int:
    """MAVLink receivers in this process (the agent's link; the mission's RemoteDrone opens none)."""
    return [t.name for t in threading.enumerate()].count("mav-rx")


def test_abort_during_a_goto_holds_the_drone_and_ends_the_goto(fleet) -> None:
    link = fleet.link
    engine = _engine(fleet, *UP, FAR)
    thread, out = _in_background(engine)
    _wait_moving(fleet)
    engine.abort("operator")
    thread.join(30.0)
    result = out[0]
    assert result.outcome == "aborted"
    assert result.root.measured["drones_made_safe"] == {"drone": "hold"}
    wait_for(lambda: _goto_threads() == [], "the go-to cancelled, its thread ended", 5.0)
    assert _link_threads() == 1  # one link, the agent's
    assert not fleet.agent.action_running()
    assert fleet.drone.state().mode == "guided"  # the mission side sees it through the agent
    point = fleet.holds_at()
    assert point[0] < 30.0  # where the abort found it, nowhere near the go-to's point
    assert link.state().mode == "guided" and link.state().armed


def test_a_step_timeout_does_the_missions_on_failure_action(fleet) -> None:
    engine = _engine(fleet, *UP, {**FAR, "timeout_s": 1.0}, on_failure="land")
    result = engine.run()
    assert result.outcome == "failure" and "timed out" in result.reason
    assert result.root.measured["drones_made_safe"] == {"drone": "land"}
    wait_for(lambda: _goto_threads() == [], "the go-to ended", 5.0)
    assert fleet.watch(lambda s: s.mode == "land", 10.0) is not None


def test_a_failed_drone_step_does_the_missions_on_failure_action(fleet) -> None:
    # a hold within 1 mm cannot settle (the estimate wanders by centimetres): NotConfirmed, a failure
    strict = {"type": "drone", "name": "hold too tight", "action": "hold", "duration_s": 1.0,
              "tolerance_m": 0.001}
    result = _engine(fleet, *UP, strict, on_failure="rtl").run()
    assert result.outcome == "failure" and "hold too tight" in result.reason
    assert result.records("drone")[-1].measured["error"] == "NotConfirmed"
    assert result.root.measured["drones_made_safe"] == {"drone": "rtl"}
    assert fleet.watch(lambda s: s.mode == "rtl", 10.0) is not None


def test_pause_holds_the_drone_and_resume_finishes_the_goto(fleet) -> None:
    link = fleet.link
    near = {"type": "drone", "action": "goto", "position_ned_m": [12.0, 0.0, -2.0], "tolerance_m": 0.5}
    engine = _engine(fleet, *UP, near)
    thread, out = _in_background(engine)
    _wait_moving(fleet)
    engine.pause()
    # the engine holds the drone on its next tick: the agent's go-to action is cancelled
    wait_for(lambda: _goto_threads() == [], "the go-to cancelled by the pause", 10.0)
    assert fleet.holds_at()[0] < 11.0  # paused: it holds short of the go-to's point
    assert engine.state == "paused"
    engine.resume()
    thread.join(60.0)
    assert out[0].outcome == "success", out[0].reason
    assert link.state().distance_to_m((12.0, 0.0, -2.0)) < 0.6


def test_a_goto_steps_speed_reaches_the_vehicle_through_the_drones_agent(fleet) -> None:
    """`speed_m_s` on a goto step: the agent's link moves the target at that speed (a plain 3 m go-to
    is over in ~2.5 s), and a speed on any other drone action is refused when the file is read."""
    from pydantic import ValidationError

    slow = {"type": "drone", "name": "slow", "action": "goto", "position_ned_m": [3.0, 0.0, -2.0],
            "tolerance_m": 0.3, "speed_m_s": 0.5}
    result = _engine(fleet, *UP, slow).run()
    assert result.outcome == "success", result.reason
    record = next(r for r in result.records("drone") if r.name == "slow")
    assert record.ended_s - record.started_s >= (3.0 - 0.3) / 0.5
    assert fleet.link.state().distance_to_m((3.0, 0.0, -2.0)) < 0.5
    with pytest.raises(ValidationError, match="speed_m_s"):
        MissionSpec.model_validate({"name": "t", "steps": [{"type": "drone", "action": "hold",
                                                            "duration_s": 1.0, "speed_m_s": 0.5}]})


def test_the_mode_step_flies_px4_through_offboard(drone_fleet) -> None:
    px4 = drone_fleet("--autopilot", "px4", "--time-scale", "3", setpoint_hz=10)
    result = _engine(px4, *_mode_mission("OFFBOARD")).run()
    assert result.outcome == "success", result.reason
    offboard = next(r for r in result.records("drone") if r.name == "flight mode")
    assert offboard.measured["mode"] == "guided"  # PX4 OFFBOARD is our `guided`
    assert px4.link.state().autopilot == "px4"


def test_the_same_mode_step_flies_ardupilot_through_guided(drone_fleet) -> None:
    ardupilot = drone_fleet("--time-scale", "3")
    result = _engine(ardupilot, *_mode_mission("GUIDED")).run()
    assert result.outcome == "success", result.reason
    assert next(r for r in result.records("drone") if r.name == "flight mode").measured["mode"] == "guided"
    assert ardupilot.link.state().autopilot == "ardupilot"


def _mode_mission(mode: str) -> list[dict]:
    """Arm, take off, switch to `mode` by a mode step (PX4 ends a take-off in loiter), fly a go-to, land."""
    return [
        {"type": "drone", "action": "arm"},
        {"type": "drone", "action": "takeoff", "altitude_m": 3.0},
        {"type": "drone", "name": "flight mode", "action": "mode", "mode": mode},
        {"type": "drone", "action": "goto", "position_ned_m": [3.0, 1.0, -3.0], "tolerance_m": 0.4},
        {"type": "drone", "action": "land"},
    ]


def test_a_mode_step_needs_its_mode() -> None:
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="needs `mode`"):
        MissionSpec.model_validate({"name": "t", "steps": [{"type": "drone", "action": "mode"}]})
