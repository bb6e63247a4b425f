"""Fleet test fixtures: an embedded router on a free loopback port, agents in their own processes."""

from __future__ import annotations

import subprocess
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from fleetproc import free_tcp_port, start_agent, stop_process

from spirob_fleet.fleet.client import FleetClient
from spirob_fleet.fleet.network import FleetNetwork, ZenohMode, open_session


@pytest.fixture(scope="module")
def router_endpoint() -> Iterator[str]:
    """An embedded Zenoh router (Python session in router mode) on a free loopback port."""
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    session = open_session(FleetNetwork(mode=ZenohMode.ROUTER, listen=(endpoint,), connect=()))
    try:
        yield endpoint
    finally:
        session.close()


@pytest.fixture(scope="module")
def spawn(router_endpoint: str) -> Iterator[Callable[..., subprocess.Popen]]:
    """Start agents for the module; every one is stopped at teardown."""
    procs: list[subprocess.Popen] = []

    def _spawn(device_file: Path | str, *extra: str) -> subprocess.Popen:
        proc = start_agent(router_endpoint, device_file, *extra)
        procs.append(proc)
        return proc

    try:
        yield _spawn
    finally:
        for proc in procs:
            stop_process(proc)


@pytest.fixture(scope="module")
def client(router_endpoint: str) -> Iterator[FleetClient]:
    """A FleetClient on the module's router."""
    c = FleetClient.connect(FleetNetwork(connect=(router_endpoint,)))
    try:
        yield c
    finally:
        c.close()
