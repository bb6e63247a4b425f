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


def run_agents(
    configs: list[DeviceConfig],
    networks: list[FleetNetwork],
    stop: threading.Event,
    *,
    recorder_factory: RecorderFactory | None = None,
    telemetry_hz: float | None = None,
    on_ready: Callable[[DeviceAgent], None] | None = None,
    runs_dir: str | None = None,
    record_on_host: bool = False,
) -> None:
    """Serve several devices from this process, one agent each (on its own network: its session and
    credentials), until `stop` is set.

    Their dji_can devices share one owner per CAN bus (spirob_fleet.backends.can_bus), so devices
    whose motors share a command frame merge their currents instead of overwriting each other's.
    """
    from spirob_fleet.backends.can_bus import BusOwners

    buses = BusOwners()
    threads = []
    errors: list[BaseException] = []

    def serve(config: DeviceConfig, network: FleetNetwork) -> None:
        try:
            run_agent(config, network, stop, recorder_factory=recorder_factory, telemetry_hz=telemetry_hz,
                      on_ready=on_ready, buses=buses, runs_dir=runs_dir,
                      record_on_host=record_on_host)
        except BaseException as exc:
            errors.append(exc)
            stop.set()

    for config, network in zip(configs, networks, strict=True):
        thread = threading.Thread(target=serve, args=(config, network), name=f"agent:{config.name}")
        thread.start()
        threads.append(thread)
    for thread in threads:
        thread.join()
    if errors:
        raise errors[0]


def run_agent(
    config: DeviceConfig,
    network: FleetNetwork,
    stop: threading.Event,
    *,
    recorder_factory: RecorderFactory | None = None,
    telemetry_hz: float | None = None,
    on_ready: Callable[[DeviceAgent], None] | None = None,
    buses: Any = None,
    runs_dir: str | None = None,
    record_on_host: bool = False,
) -> None:
    """Build the backend, open a session, serve the device until `stop` is set; always cleans up."""
    backend = create_backend(config, buses=buses)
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
            record_on_host=record_on_host,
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
