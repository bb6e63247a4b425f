"""Fixtures for the drone tests: the built-in vehicle sim as a separate process on a free UDP port."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.readiness import log_contains, wait_for

os.environ.setdefault("MAVLINK20", "1")


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that nothing is bound to right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class SimProcess:
    """A running `spirob-fleet drone sim`: its process, the URL a link uses, and its log file."""

    proc: subprocess.Popen
    url: str
    listen: str
    log_path: Path

    def wait_ready(self, timeout_s: float = 20.0) -> None:
        """Block until the sim has printed its start line (its socket is bound by then); NotReady if not."""
        wait_for(log_contains(self.log_path, "vehicle sim"), f"the vehicle sim on {self.listen}", timeout_s,
                 proc=self.proc, log_path=self.log_path)

    def log(self) -> str:
        """Everything the sim wrote to stderr so far."""
        return self.log_path.read_text(encoding="utf-8", errors="replace")


@pytest.fixture
def vehicle_sim(tmp_path: Path) -> Iterator:
    """Factory: start a vehicle sim process with extra CLI args; every one is killed at teardown."""
    started: list[SimProcess] = []

    def start(
        *args: str, udpout: bool = False, tcp: bool = False, pty: bool = False, port: int | None = None
    ) -> SimProcess:
        port = port or free_udp_port()
        listen = f"udpout:127.0.0.1:{port}" if udpout else f"udpin:127.0.0.1:{port}"
        url = f"udpin:127.0.0.1:{port}" if udpout else f"udpout:127.0.0.1:{port}"
        if tcp:
            listen, url = f"tcpin:127.0.0.1:{port}", f"tcp:127.0.0.1:{port}"
        if pty:
            listen, url = "pty", ""  # the device path is read from the sim's start line
        log_path = tmp_path / f"sim_{port}.log"
        with log_path.open("w") as log:
            proc = subprocess.Popen(
                [sys.executable, "-m", "spirob_fleet.drone.vehicle_sim", "--listen", listen, *args],
                stdout=log,
                stderr=subprocess.STDOUT,
                cwd=Path(__file__).resolve().parents[2],
            )
        sim = SimProcess(proc, url, listen, log_path)
        started.append(sim)
        if pty:
            import re

            sim.wait_ready()
            sim.url = re.search(r"serial device (\S+)", sim.log()).group(1)
        return sim

    try:
        yield start
    finally:
        for sim in started:
            if sim.proc.poll() is None:
                sim.proc.kill()
            sim.proc.wait(timeout=5)


@dataclass
class DroneFleet:
    """A router on loopback, the drone's agent (in this process, holding the one DroneLink to a vehicle
    sim over UDP), and a mission-side FleetClient with its RemoteDrone (which opens no link)."""

    endpoint: str
    sim: SimProcess
    link: object
    agent: object
    client: object
    drone: object

    def watch(self, predicate, timeout_s: float):
        """link.wait_for as an observer: looked at again after a Cancelled. The agent cancels the action
        in flight when the next one starts and on the mission's safe pass (on its own thread: that can
        land after the mission returned), and DroneLink.cancel ends every wait on the link."""
        from spirob_fleet.drone.errors import Cancelled

        deadline = time.monotonic() + timeout_s
        while True:
            try:
                return self.link.wait_for(predicate, max(0.0, deadline - time.monotonic()))
            except Cancelled:
                if time.monotonic() >= deadline:
                    return None

    def holds_at(self, radius_m: float = 0.5, duration_s: float = 2.0) -> tuple[float, float, float]:
        """The point the drone holds (its agent's setpoint, published as the state's target): the vehicle
        comes to rest within radius_m of it (a moving drone overshoots, then returns) and stays there
        for duration_s. The agent's cancel of its actions (an abort's or a pause's hold, handled on its
        own thread, can land after the mission has returned) ends every wait on its link, this
        observer's too: then it looks again, from the target published after it."""
        from spirob_fleet.drone.errors import Cancelled

        for _ in range(3):
            try:
                return self._holds_at_once(radius_m, duration_s)
            except Cancelled:
                continue
        return self._holds_at_once(radius_m, duration_s)

    def _holds_at_once(self, radius_m: float, duration_s: float) -> tuple[float, float, float]:
        client, link = self.client, self.link
        seen = client.stats["drone"].received  # a sample published after the hold, not one from before it
        client.wait_until(lambda: client.stats["drone"].received >= seen + 2, 5.0, "fresh drone telemetry")
        east, north, up = client.state("drone").target_position_m
        point = (north, east, -up)
        assert link.wait_for(lambda s: s.speed_m_s < 0.3 and s.distance_to_m(point) < radius_m, 20.0), point
        assert link.wait_for(lambda s: s.distance_to_m(point) > radius_m, duration_s) is None, point
        return point


@pytest.fixture
def drone_fleet(vehicle_sim, tcp_port) -> Iterator:
    """Factory: drone_fleet(*sim_args, setpoint_hz=5) starts all of DroneFleet; all closed at teardown."""
    from contextlib import ExitStack

    from spirob_fleet.drone.agent import DroneAgent
    from spirob_fleet.drone.config import LinkOptions
    from spirob_fleet.drone.link import DroneLink
    from spirob_fleet.drone.remote import RemoteDrone
    from spirob_fleet.fleet.client import FleetClient
    from spirob_fleet.fleet.network import FleetNetwork, ZenohMode, open_session

    stack = ExitStack()

    def start(*sim_args: str, setpoint_hz: float = 5.0) -> DroneFleet:
        endpoint = f"tcp/127.0.0.1:{tcp_port}"
        router = open_session(FleetNetwork(mode=ZenohMode.ROUTER, listen=(endpoint,), connect=()))
        stack.callback(router.close)
        sim = vehicle_sim("--prearm-delay", "0.2", "--gcs-failsafe", "0", *sim_args)
        agent_session = open_session(FleetNetwork(mode=ZenohMode.CLIENT, connect=(endpoint,)))
        stack.callback(agent_session.close)
        options = LinkOptions(connect_timeout_s=20, setpoint_hz=setpoint_hz)
        link = stack.enter_context(DroneLink(sim.url, options))
        agent = stack.enter_context(DroneAgent(link, agent_session, "drone"))
        client = FleetClient.connect(FleetNetwork(mode=ZenohMode.CLIENT, connect=(endpoint,)),
                                     holder="mission")
        stack.callback(client.close)
        # alive and its first state heard (tests read client.state("drone") at once)
        client.wait_for_devices(["drone"], timeout_s=10.0)
        drone = RemoteDrone(client, client._session, "drone")
        stack.callback(drone.close)
        drone.wait_ready(10.0)
        return DroneFleet(endpoint, sim, link, agent, client, drone)

    try:
        yield start
    finally:
        stack.close()
