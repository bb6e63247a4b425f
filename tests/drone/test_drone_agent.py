"""The drone agent: the drone as a fleet device, against the built-in vehicle sim over UDP.

Its commands need the lease (another client is refused, naming the holder; any operator may make
it hold), bad input is a typed error, an action's DroneError comes back with its type and MAV_RESULT,
the fleet's e-stop makes it hold and refuses flight until a reset, a driver that goes silent makes
it hold, and its liveliness token comes and goes with it.
"""

from __future__ import annotations

import math

import pytest

from spirob_fleet.drone.errors import CommandDenied, InvalidArgument
from spirob_fleet.errors import BadRequest, CommandError, DeviceFault, LeaseHeld
from spirob_fleet.fleet.client import FleetClient
from spirob_fleet.fleet.network import FleetNetwork, ZenohMode
from tests.readiness import wait_for


def _other_client(endpoint: str) -> FleetClient:
    client = FleetClient.connect(FleetNetwork(mode=ZenohMode.CLIENT, connect=(endpoint,)), holder="intruder")
    client.wait_until(lambda: "drone" in client.alive, 10.0, "the drone")
    return client


def _take_off(drone, altitude_m: float = 2.0) -> None:
    drone.set_mode("guided")
    drone.arm()
    drone.takeoff(altitude_m)


def test_commands_are_leased_typed_and_refused_clearly(drone_fleet) -> None:
    fleet = drone_fleet()
    drone, client = fleet.drone, fleet.client
    # an action the autopilot refuses comes back as its own DroneError, with its MAV_RESULT
    with pytest.raises(CommandDenied) as denied:
        drone.takeoff(2.0)  # disarmed
    assert denied.value.result == 4 and "takeoff" in denied.value.call  # MAV_RESULT_FAILED
    # bad input never reaches the link: a typed error naming the field
    with pytest.raises(BadRequest, match="position_ned_m"):
        client.command("drone", "goto", position_ned_m=[1.0, math.nan, -2.0])
    with pytest.raises(BadRequest, match="unknown drone op"):
        client.command("drone", "fly_away")
    with pytest.raises(InvalidArgument):
        drone.set_position_target_ned(1.0, math.inf, -2.0)
    with pytest.raises(CommandError, match="needs mode guided"):  # the link's WrongMode, across Zenoh
        drone.set_position_target_ned(1.0, 0.0, -2.0)
    _take_off(drone)
    other = _other_client(fleet.endpoint)
    try:
        with pytest.raises(LeaseHeld) as held:
            other.command("drone", "goto", position_ned_m=[5.0, 0.0, -2.0])
        assert held.value.holder == "mission"
        assert other.command("drone", "hold_here")["state"]["armed"] is True  # any operator may stop it
        assert other.command("drone", "state")["holder"] == "mission"
    finally:
        other.close()
    drone.set_position_target_ned(1.0, 0.5, -2.0)
    assert drone.wait_for(lambda s: s.distance_to_m((1.0, 0.5, -2.0)) < 0.3, 30.0) is not None
    assert drone.land().armed is False


def test_estop_holds_the_drone_and_refuses_flight_until_reset(drone_fleet) -> None:
    fleet = drone_fleet()
    drone, client, link = fleet.drone, fleet.client, fleet.link
    _take_off(drone)
    drone.set_position_target_ned(30.0, 0.0, -2.0)
    assert link.wait_for(lambda s: s.speed_m_s > 1.0, 30.0) is not None
    report = client.estop_acked("test")
    assert report.stopped == ("drone",)
    point = fleet.holds_at()
    assert point[0] < 25.0 and link.state().armed  # held where the stop found it, not dropped
    assert client.state("drone").lifecycle.value == "fault"
    with pytest.raises(DeviceFault, match="emergency stop"):
        drone.set_position_target_ned(30.0, 0.0, -2.0)
    client.reset("drone")
    wait_for(lambda: client.state("drone").lifecycle.value == "active", "the drone active again", 5.0)
    drone.set_position_target_ned(point[0] + 1.0, 0.0, -2.0)
    assert drone.land().armed is False


def test_a_driver_that_goes_silent_leaves_the_drone_holding(drone_fleet) -> None:
    fleet = drone_fleet()
    client, link = fleet.client, fleet.link
    _take_off(fleet.drone)
    fleet.drone.close()  # the mission's handle gives its lease back: a new driver with a short lease
    since = client.event_count
    token = client.command("drone", "drive", holder="short-lived", lease_s=3.0)["lease"]
    client.command("drone", "target", lease=token, position_ned_m=[30.0, 0.0, -2.0])
    assert link.wait_for(lambda s: s.speed_m_s > 1.0, 10.0) is not None  # on its way, then no renewal
    lapse = client.wait_for_event("drone", "lease_lapsed", 10.0, since=since)
    assert lapse["data"]["mode"] == "guided"
    assert fleet.holds_at()[0] < 25.0  # it holds short of the silent driver's target, 30 m north


def test_its_liveliness_token_goes_with_the_agent(drone_fleet) -> None:
    fleet = drone_fleet()
    client = fleet.client
    assert "drone" in client.devices()
    state = client.state("drone")  # the pose-mount fields of its state: status and preflight read them
    assert state.lifecycle.value == "active" and len(state.position_m) == 3
    assert client.info("drone")["kind"] == "drone"
    fleet.agent.close()
    client.wait_until(lambda: "drone" not in client.alive, 5.0, "the drone's token gone")


def test_a_lost_link_is_told_to_the_mission_by_the_agent(drone_fleet) -> None:
    import os
    import signal

    fleet = drone_fleet()
    lost, regained = [], []
    fleet.drone.on_link_lost(lost.append)
    fleet.drone.on_link_regained(regained.append)
    os.kill(fleet.sim.proc.pid, signal.SIGSTOP)  # the vehicle falls silent
    try:
        wait_for(lambda: bool(lost), "the link_lost event at the mission's RemoteDrone", 15.0)
        assert lost[0].heartbeat_age_s > lost[0].timeout_s > 0
        assert fleet.drone.wait_for(lambda s: s.link_lost, 2.0, raise_on_link_loss=False) is not None
        wait_for(lambda: fleet.client.state("drone").lifecycle.value == "fault", "the fleet sees it too", 2.0)
    finally:
        os.kill(fleet.sim.proc.pid, signal.SIGCONT)
    wait_for(lambda: bool(regained), "the link_regained event", 15.0)
    assert not fleet.drone.wait_for(lambda s: not s.link_lost, 5.0, raise_on_link_loss=False).link_lost


def test_waiting_on_a_drone_whose_agent_stopped_ends_as_agent_silent(drone_fleet, capsys) -> None:
    """A mission that failed waits for its drone to land, but not for one whose agent is gone: the
    wait ends on the agent's silence (AgentSilent), and the mission's wait warns instead of
    sitting out RTL_AFTER_FAILURE_S."""
    from spirob_fleet.drone.errors import AgentSilent
    from spirob_fleet.mission.live import _wait_landed

    fleet = drone_fleet()
    _take_off(fleet.drone)
    # while the agent publishes, a silence limit does not end the wait early
    assert fleet.drone.wait_for(lambda s: False, 2.0, max_silence_s=1.0) is None
    fleet.agent.close()  # the vehicle flies on, armed; nobody tells the mission
    with pytest.raises(AgentSilent, match="no state from the drone agent 'drone'"):
        fleet.drone.wait_for(lambda s: not s.armed, 60.0, max_silence_s=1.0)
    _wait_landed({"drone": fleet.drone})
    assert "no state from the drone agent 'drone'" in capsys.readouterr().err
