"""Run one device's agent (or an embedded router) until told to stop; used by the CLI and the tests."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any

from spirob_fleet.backends import create_backend
from spirob_fleet.device_config import DeviceConfig
from spirob_fleet.fleet.agent import DeviceAgent, RecorderFactory
from spirob_fleet.fleet.keys import FleetKeys
from spirob_fleet.fleet.network import FleetNetwork, ZenohMode, open_session

log = logging.getLogger(__name__)


def run_agent(
    config: DeviceConfig,
    network: FleetNetwork,
    stop: threading.Event,
    *,
    recorder_factory: RecorderFactory | None = None,
    telemetry_hz: float | None = None,
    on_ready: Callable[[DeviceAgent], None] | None = None,
    runs_dir: str | None = None,
) -> None:
    """Build the backend, open a session, serve the device until `stop` is set; always cleans up."""
    backend = create_backend(config)
    try:
        session = open_session(network)
    except Exception:
        backend.close()
        raise
    try:
        agent = DeviceAgent(
            config,
            backend,
            session,
            keys=FleetKeys(network.fleet),
            recorder_factory=recorder_factory,
            telemetry_hz=telemetry_hz,
            runs_dir=runs_dir,
        )
        with agent:
            if on_ready is not None:
                on_ready(agent)
            while not stop.wait(0.2):
                pass
    finally:
        session.close()


def run_router(
    network: FleetNetwork, stop: threading.Event, on_ready: Callable[[Any], None] | None = None
) -> None:
    """Open a session in router mode on `network.listen` and keep it until `stop` is set."""
    if network.mode is not ZenohMode.ROUTER:
        network = network.model_copy(update={"mode": ZenohMode.ROUTER})
    session = open_session(network)
    try:
        if on_ready is not None:
            on_ready(session)
        while not stop.wait(0.2):
            pass
    finally:
        session.close()
