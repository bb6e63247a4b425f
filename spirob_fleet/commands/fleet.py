"""`spirob-fleet agent | up | status | cmd | router`: run and drive the fleet's device agents."""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

from spirob_fleet.errors import ConfigError

DEFAULT_DEVICES_DIR = "devices"


def _add_network(p: argparse.ArgumentParser, *, listen_default: list[str] | None = None) -> None:
    g = p.add_argument_group("zenoh network")
    g.add_argument("--fleet", default="default", help="fleet name (the key space spirob/<fleet>/…)")
    g.add_argument("--mode", choices=["peer", "client", "router"], default=None, help="zenoh mode")
    g.add_argument(
        "--connect",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="endpoint to connect to (repeatable; default tcp/127.0.0.1:7447)",
    )
    g.add_argument(
        "--listen",
        action="append",
        default=listen_default,
        metavar="ENDPOINT",
        help="endpoint to listen on (repeatable)",
    )
    g.add_argument("--network", metavar="YAML", help="a FleetNetwork file (fleet, mode, listen, connect, …)")
    g.add_argument("--multicast-scouting", action="store_true", help="find peers on the LAN by multicast")


def network_from_args(args: argparse.Namespace, *, mode: str | None = None, no_connect: bool = False) -> Any:
    """The FleetNetwork the network flags describe (a --network file first, flags on top)."""
    from spirob_fleet.fleet.network import FleetNetwork
    from spirob_fleet.yamlio import load_yaml_model

    net = load_yaml_model(args.network, FleetNetwork, what="network file") if args.network else FleetNetwork()
    update: dict[str, Any] = {}
    if args.fleet != "default" or not args.network:
        update["fleet"] = args.fleet
    if args.mode or mode:
        update["mode"] = args.mode or mode
    if args.connect is not None:
        update["connect"] = tuple(args.connect)
    elif no_connect and not args.network:
        update["connect"] = ()
    if args.listen is not None:
        update["listen"] = tuple(args.listen)
    if args.multicast_scouting:
        update["multicast_scouting"] = True
    try:
        return FleetNetwork.model_validate({**net.model_dump(), **update})
    except ValueError as exc:
        raise ConfigError(f"bad network settings: {exc}") from None


def _stop_on_signals() -> threading.Event:
    stop = threading.Event()

    def handler(signum: int, frame: object) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return stop


def _load_device(path: str, backend: str | None) -> Any:
    from spirob_fleet.device_config import load_device_file

    config = load_device_file(path)
    return config.model_copy(update={"backend": backend}) if backend else config


# --- agent / router / up ---------------------------------------------------------------------------
def _cmd_agent(args: argparse.Namespace) -> int:
    from spirob_fleet.fleet.runner import run_agent

    config = _load_device(args.device_file, args.backend)
    network = network_from_args(args)
    stop = _stop_on_signals()

    def ready(agent: Any) -> None:
        print(
            f"agent {config.name} ready: backend {config.backend}, {agent._hz:g} Hz, fleet {network.fleet}",
            flush=True,
        )

    from spirob_fleet.recording.recorder import agent_recorder

    # every agent can record a run into rerun when a mission asks it to ("record" op); with
    # --runs-dir it records on this host's disk, and `logs serve` + `logs pull` gather the run
    factory = agent_recorder
    if args.runs_dir is not None:
        from spirob_fleet.recording.ship import local_recorder_factory

        factory = local_recorder_factory(args.runs_dir)
    run_agent(config, network, stop, telemetry_hz=args.telemetry_hz, on_ready=ready, recorder_factory=factory)
    print(f"agent {config.name} stopped", flush=True)
    return 0


def _cmd_router(args: argparse.Namespace) -> int:
    from spirob_fleet.fleet.runner import run_router

    network = network_from_args(args, mode="router", no_connect=True)
    stop = _stop_on_signals()
    run_router(
        network,
        stop,
        on_ready=lambda s: print(f"router listening on {', '.join(network.listen)}", flush=True),
    )
    return 0


def _device_files(directory: str) -> list[Path]:
    files = sorted(Path(directory).glob("*.yaml"))
    if not files:
        raise ConfigError(f"no device files (*.yaml) in {directory}", hint="pass --devices DIR")
    return files


def _cmd_up(args: argparse.Namespace) -> int:
    from spirob_fleet.device_config import load_device_file
    from spirob_fleet.fleet.network import FleetNetwork, ZenohMode, open_session

    files = [Path(f) for f in args.only] if args.only else _device_files(args.devices)
    skip = set(args.skip or [])
    configs = [(f, load_device_file(f)) for f in files]
    configs = [(f, c) for f, c in configs if c.name not in skip]
    router_net = FleetNetwork(fleet=args.fleet, mode=ZenohMode.ROUTER, listen=tuple(args.listen), connect=())
    stop = _stop_on_signals()
    router = open_session(router_net)
    children: list[tuple[str, subprocess.Popen]] = []
    try:
        print(f"router listening on {', '.join(router_net.listen)}", flush=True)
        local = [e.replace("0.0.0.0", "127.0.0.1") for e in router_net.listen]
        for path, config in configs:
            for label, cmd in _processes_for(path, config, args, local):
                children.append((label, subprocess.Popen(cmd)))
        print(
            f"started {len(children)} processes: {', '.join(n for n, _ in children)} (Ctrl-C stops all)",
            flush=True,
        )
        while not stop.wait(0.2):
            for name, child in children:
                if child.poll() is not None and not getattr(child, "_reported", False):
                    child._reported = True  # type: ignore[attr-defined]
                    print(f"agent {name} exited with code {child.returncode}", file=sys.stderr, flush=True)
            if all(child.poll() is not None for _, child in children):
                print("every agent has exited", file=sys.stderr)
                return 1
        return 0
    finally:
        _stop_children(children)
        router.close()


def _processes_for(path: Path, config: Any, args: argparse.Namespace, endpoints: list[str]) -> list:
    """(label, argv) of the processes that serve one device file in `up`."""
    from spirob_fleet.device_config import DeviceKind

    cli = [sys.executable, "-m", "spirob_fleet.cli"]
    if config.kind is DeviceKind.DRONE:
        # the drone area's own processes: the built-in vehicle (backend sim) and the MAVLink → Zenoh bridge
        zenoh_args = ["--fleet", args.fleet, *(x for e in endpoints for x in ("--zenoh-connect", e))]
        out = []
        if config.backend == "sim":
            out.append(
                (f"{config.name} (vehicle sim)", [*cli, "drone", "sim", "--device", str(path), *zenoh_args])
            )
        out.append((f"{config.name} (bridge)", [*cli, "drone", "bridge", "--device", str(path), *zenoh_args]))
        return out
    cmd = [*cli, "agent", str(path), "--fleet", args.fleet, *(x for e in endpoints for x in ("--connect", e))]
    if args.backend and config.kind is DeviceKind.CABLE_GROUP:
        cmd += ["--backend", args.backend]
    return [(config.name, cmd)]


def _stop_children(children: list[tuple[str, subprocess.Popen]], timeout_s: float = 5.0) -> None:
    for _, child in children:
        if child.poll() is None:
            child.send_signal(signal.SIGTERM)
    deadline = time.monotonic() + timeout_s
    for name, child in children:
        try:
            child.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            print(f"agent {name} did not stop in {timeout_s:g} s; killing it", file=sys.stderr)
            child.kill()
            child.wait()


# --- status ----------------------------------------------------------------------------------------
def status_rows(client: Any, since: dict[str, tuple[int, float]] | None = None) -> list[dict[str, Any]]:
    """One row per alive device: lifecycle, modes, tensions, faults, telemetry age and rate.

    The rate is counted since `since` (device → (received, perf_counter_s)), which is updated.
    """
    from spirob_fleet.cable.models import GroupState

    rows = []
    now = time.perf_counter()
    for name in client.devices():
        sample = client.latest.get(name)
        stats = client.stats.get(name)
        row: dict[str, Any] = {"device": name, "lifecycle": "?", "modes": "", "tensions_n": "", "fault": ""}
        if sample is not None:
            st = sample.state
            row["lifecycle"] = st.lifecycle.value
            row["fault"] = st.fault or ""
            if isinstance(st, GroupState):
                row["modes"] = " ".join(m.value for m in st.modes)
                row["tensions_n"] = " ".join(f"{c.tension_n:.1f}" for c in st.cables)
                row["lengths_m"] = " ".join(f"{c.length_m:+.3f}" for c in st.cables)
            else:
                row["modes"] = "moving" if st.moving else "still"
                row["lengths_m"] = "pos " + " ".join(f"{x:+.3f}" for x in st.position_m)
            row["age_ms"] = round((now - stats.last_rx_s) * 1000, 1) if stats else None
            row["rate_hz"] = None
            if stats is not None and since is not None:
                count0, t0 = since.get(name, (stats.received, now))
                if now > t0 and name in since:
                    row["rate_hz"] = round((stats.received - count0) / (now - t0), 1)
                since[name] = (stats.received, now)
        rows.append(row)
    return rows


def format_table(rows: list[dict[str, Any]]) -> str:
    """A plain text table of status rows."""
    cols = ["device", "lifecycle", "modes", "tensions_n", "lengths_m", "rate_hz", "age_ms", "fault"]
    if not rows:
        return "no devices alive"
    text = [[str(r.get(c, "") if r.get(c) is not None else "") for c in cols] for r in rows]
    widths = [max(len(c), *(len(t[i]) for t in text)) for i, c in enumerate(cols)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(cols, widths, strict=True))]
    lines += ["  ".join(v.ljust(w) for v, w in zip(t, widths, strict=True)) for t in text]
    return "\n".join(lines)


def _cmd_status(args: argparse.Namespace) -> int:
    from spirob_fleet.fleet.client import FleetClient

    stop = _stop_on_signals()
    with FleetClient.connect(network_from_args(args)) as client:
        since: dict[str, tuple[int, float]] = {}
        stop.wait(min(0.2, args.settle_s))
        status_rows(client, since)
        stop.wait(max(0.0, args.settle_s - 0.2))
        while True:
            rows = status_rows(client, since)
            if args.json:
                print(json.dumps(rows), flush=True)
            else:
                if not args.once:
                    print("\x1b[2J\x1b[H", end="")
                print(format_table(rows), flush=True)
            if args.once or stop.wait(args.period_s):
                return 0


# --- cmd -------------------------------------------------------------------------------------------
def _cmd_cmd(args: argparse.Namespace) -> int:
    from spirob_fleet.fleet.client import FleetClient

    with FleetClient.connect(network_from_args(args)) as client:
        if args.action == "estop":  # fleet-wide: any device name (e.g. `all`) will do
            client.estop(args.reason)
            print("emergency stop sent to fleet " + client.keys.fleet)
            return 0
        try:
            client.wait_until(lambda: args.device in client.alive, args.timeout_s, f"device {args.device}")
        except TimeoutError:
            from spirob_fleet.errors import UnknownDevice

            raise UnknownDevice(
                f"no device {args.device!r} alive (alive: {client.devices()})",
                device=args.device,
                hint="start it (spirob-fleet up) or check --fleet",
            ) from None
        action = args.action
        if action == "cable":
            result = client.set_cable(args.device, args.cable, args.cable_mode, args.setpoint)
        elif action == "move":
            result = client.move(args.device, args.position_m, args.quat_wxyz, args.speed_m_s)
        elif action == "safe":
            result = client.safe(args.device, args.safe_action)
        elif action == "threshold":
            result = client.set_contact_threshold(args.device, args.current_a, args.cable)
        else:
            result = client.command(args.device, action, timeout_s=args.timeout_s)
        if args.hold_s > 0:
            client.drive(args.device)
            time.sleep(args.hold_s)
        print(json.dumps(result, indent=None))
        return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add this area's subcommands to the CLI."""
    p = sub.add_parser("agent", help="run the Zenoh agent of one device file")
    p.add_argument("device_file", help="devices/<name>.yaml")
    p.add_argument("--backend", help="override the file's backend (e.g. ideal, sim, dji_can)")
    p.add_argument("--telemetry-hz", type=float, default=None, help="override the file's telemetry rate")
    p.add_argument(
        "--runs-dir",
        type=Path,
        default=None,
        help="record missions' runs on this host, into DIR/<run_id>/ (served by `logs serve`, "
        "gathered by `logs pull`), instead of the mission's path",
    )
    _add_network(p)
    p.set_defaults(func=_cmd_agent)

    p = sub.add_parser("up", help="run the whole fleet from devices/: a router and one agent process each")
    p.add_argument("--devices", default=DEFAULT_DEVICES_DIR, help="folder of device files")
    p.add_argument("--only", nargs="+", metavar="FILE", help="these device files instead of the folder")
    p.add_argument("--skip", nargs="+", metavar="DEVICE", help="device names to leave out")
    p.add_argument("--backend", help="backend for every cable group (pose mounts keep theirs)")
    p.add_argument("--fleet", default="default")
    p.add_argument(
        "--listen",
        action="append",
        default=None,
        metavar="ENDPOINT",
        help="router endpoint (default tcp/127.0.0.1:7447)",
    )
    p.set_defaults(func=lambda a: _cmd_up(_default_listen(a)))

    p = sub.add_parser("status", help="a live table of the fleet's devices")
    p.add_argument("--once", action="store_true", help="print one table and exit")
    p.add_argument("--json", action="store_true", help="rows as JSON lines")
    p.add_argument("--period-s", type=float, default=0.5)
    p.add_argument("--settle-s", type=float, default=0.6, help="time to discover devices before printing")
    _add_network(p)
    p.set_defaults(func=_cmd_status)

    p = sub.add_parser("cmd", help="send one command to a device")
    p.add_argument("device")
    p.add_argument("--timeout-s", type=float, default=3.0)
    p.add_argument("--hold-s", type=float, default=0.0, help="keep the watchdog fed this long afterwards")
    _add_network(p)
    acts = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    for name, text in [
        ("activate", "configured/inactive → active"),
        ("deactivate", "active → inactive"),
        ("reset", "clear a fault or emergency stop"),
        ("info", "the device's description"),
        ("state", "its latest state"),
        ("keepalive", "feed its watchdog"),
    ]:
        acts.add_parser(name, help=text)
    a = acts.add_parser("safe", help="safe state now (its own, or hold/relax)")
    a.add_argument("safe_action", nargs="?", choices=["hold", "relax"])
    a = acts.add_parser("cable", help="set one cable: NAME MODE [SETPOINT] (m, m/s or N)")
    a.add_argument("cable")
    a.add_argument("cable_mode", choices=["position", "speed", "force", "relaxed"])
    a.add_argument("setpoint", type=float, nargs="?", default=0.0)
    a = acts.add_parser("move", help="move a pose mount: X Y Z [--quat W X Y Z] [--speed M_S]")
    a.add_argument("position_m", type=float, nargs=3)
    a.add_argument("--quat", dest="quat_wxyz", type=float, nargs=4)
    a.add_argument("--speed", dest="speed_m_s", type=float)
    a = acts.add_parser("threshold", help="contact event above this motor current (A)")
    a.add_argument("current_a", type=float)
    a.add_argument("--cable")
    a = acts.add_parser("estop", help="emergency stop of the whole fleet (`spirob-fleet cmd all estop`)")
    a.add_argument("reason", nargs="?", default="manual emergency stop")
    p.set_defaults(func=_cmd_cmd)

    p = sub.add_parser("router", help="run an embedded Zenoh router (fleets across hosts)")
    _add_network(p, listen_default=None)
    p.set_defaults(func=lambda a: _cmd_router(_default_listen(a)))


def _default_listen(args: argparse.Namespace) -> argparse.Namespace:
    from spirob_fleet.fleet.network import DEFAULT_ROUTER_ENDPOINT

    if args.listen is None:
        args.listen = [DEFAULT_ROUTER_ENDPOINT]
    return args
