"""A fleet across hosts on one machine: Linux network namespaces as hosts, the real CLI in each.

    smh-<tag>-lan     a switch: one bridge, the far ends of every host's veth (no address)
    smh-<tag>-router  10.77.0.1   `spirob-fleet router`
    smh-<tag>-drone   10.77.0.2   drone companion: `drone sim` + `drone bridge`, the drone_arm agent
    smh-<tag>-arms    10.77.0.3   planar_arm and rigid_arm agents
    smh-<tag>-ops     10.77.0.4   operator: missions, `status`, `logs pull`

Every host has its own folder (its "disk"): `network.yaml` (the Zenoh settings every process of the
host takes with `--network`; the fleet's credentials go into its `extra_json5` once the fleet has
them), `runs/` and one log per process. Each non-router host runs `logs serve` for its runs. The
test subnet exists only inside these namespaces; the machine's own network is never touched.
A host's link is cut on the switch side (`partition`), which is what a pulled cable does.

Needs root and `ip` (iproute2); `unavailable()` says why not, and the tests skip with that reason.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from tests.readiness import NotReady, wait_for

ROOT = Path(__file__).resolve().parents[2]
DEVICES = ROOT / "devices"
PREFIX = "smh"
STATE_DIR = Path("/run/spirob-multihost")
"""One file per live bed (its creator's pid): a bed whose creator is gone is stale and removed."""
SUBNET = "10.77.0"
ROUTER_PORT = 7447
FLEET = "mh"
HOSTS: dict[str, int] = {"router": 1, "drone": 2, "arms": 3, "ops": 4}
"""Host name → last octet of its address."""
AGENTS: dict[str, tuple[str, ...]] = {"drone": ("drone_arm",), "arms": ("planar_arm", "rigid_arm")}
LOGS_HOST = {"drone": "drone_host", "arms": "arm_host", "ops": "ops_host"}
"""The name each host serves its run files under (`logs serve --host`)."""


def unavailable() -> str | None:
    """Why namespaces cannot be made here (None: they can)."""
    if sys.platform != "linux":
        return "network namespaces need Linux"
    if os.geteuid() != 0:
        return "network namespaces need root (ip netns add)"
    if shutil.which("ip") is None:
        return "no `ip` command (iproute2)"
    probe = f"{PREFIX}-probe{secrets.token_hex(2)}"
    made = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    if made.returncode != 0:
        return f"ip netns add failed: {made.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return None


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    out = subprocess.run(["ip", *args], capture_output=True, text=True)
    if check and out.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {out.stderr.strip()}")
    return out


def _kill_namespace(ns: str) -> None:
    """SIGKILL what still runs in one of our namespaces, then delete it."""
    pids = _ip("netns", "pids", ns, check=False).stdout.split()
    for pid in pids:
        with contextlib.suppress(ProcessLookupError, ValueError):
            os.kill(int(pid), signal.SIGKILL)
    _ip("netns", "del", ns, check=False)


def cleanup_stale() -> list[str]:
    """Remove our namespaces (smh-<tag>-*) whose bed's creator is no longer running."""
    live = set()
    if STATE_DIR.is_dir():
        for f in STATE_DIR.glob("*.json"):
            with contextlib.suppress(ValueError, OSError):
                pid = json.loads(f.read_text())["pid"]
                if Path(f"/proc/{pid}").exists():
                    live.add(f.stem)
                    continue
            f.unlink(missing_ok=True)
    removed = []
    for line in _ip("netns", "list", check=False).stdout.splitlines():
        ns = line.split()[0] if line.strip() else ""
        parts = ns.split("-")
        if len(parts) >= 2 and parts[0] == PREFIX and parts[1] not in live:
            _kill_namespace(ns)
            removed.append(ns)
    return removed


@dataclass
class Proc:
    """One process of the bed: its host, label, Popen and log file."""

    host: str
    label: str
    popen: subprocess.Popen
    log: Path
    log_offset: int = 0
    """Where this process's output starts in its log (a restarted process appends to the same file)."""

    def output(self) -> str:
        """What this process has printed so far."""
        if not self.log.exists():
            return ""
        with open(self.log, "rb") as f:
            f.seek(self.log_offset)
            return f.read().decode(errors="replace")

    def alive(self) -> bool:
        return self.popen.poll() is None

    def stop(self, timeout_s: float = 5.0) -> None:
        """SIGTERM, then SIGKILL if it lingers; always reaped."""
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGTERM)
            try:
                self.popen.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()


@dataclass
class Bed:
    """The namespaces, their folders and the processes started in them."""

    base: Path
    tag: str = field(default_factory=lambda: secrets.token_hex(2))
    procs: list[Proc] = field(default_factory=list)
    backend: str = "ideal"
    extra_json5: dict = field(default_factory=dict)
    """Zenoh settings every host's network file adds (e.g. {"transport/link/tx/lease": 3000})."""

    # --- names -------------------------------------------------------------------------------------
    def ns(self, host: str) -> str:
        return f"{PREFIX}-{self.tag}-{host}"

    def addr(self, host: str) -> str:
        return f"{SUBNET}.{HOSTS[host]}"

    def veth(self, host: str, side: str) -> str:
        return f"{PREFIX}{self.tag}{host[:3]}{side}"  # ≤ 15 characters

    @property
    def router_endpoint(self) -> str:
        return f"tcp/{self.addr('router')}:{ROUTER_PORT}"

    def dir(self, host: str) -> Path:
        return self.base / host

    def network_file(self, host: str) -> Path:
        return self.dir(host) / "network.yaml"

    def runs_dir(self, host: str) -> Path:
        return self.dir(host) / "runs"

    # --- namespaces --------------------------------------------------------------------------------
    def create(self) -> Bed:
        """Make the switch and the hosts, their links and folders (undone by `destroy`)."""
        cleanup_stale()
        STATE_DIR.mkdir(parents=True, exist_ok=True)
        (STATE_DIR / f"{self.tag}.json").write_text(json.dumps({"pid": os.getpid(), "base": str(self.base)}))
        lan = self.ns("lan")
        _ip("netns", "add", lan)
        _ip("-n", lan, "link", "add", "br0", "type", "bridge")
        _ip("-n", lan, "link", "set", "br0", "up")
        for host in HOSTS:
            ns, inner, outer = self.ns(host), self.veth(host, "h"), self.veth(host, "s")
            _ip("netns", "add", ns)
            _ip("link", "add", inner, "netns", ns, "type", "veth", "peer", "name", outer, "netns", lan)
            _ip("-n", lan, "link", "set", outer, "master", "br0", "up")
            _ip("-n", ns, "addr", "add", f"{self.addr(host)}/24", "dev", inner)
            _ip("-n", ns, "link", "set", inner, "up")
            _ip("-n", ns, "link", "set", "lo", "up")
            self.runs_dir(host).mkdir(parents=True, exist_ok=True)
            self._write_network(host)
        return self

    def _write_network(self, host: str) -> None:
        # Credentials (issue 17) plug in here: add transport/auth/usrpwd/{user,password} of this host's
        # role to extra_json5 (and the router's usrpwd dictionary_file to the router's file).
        if host == "router":
            net = {"fleet": FLEET, "mode": "router", "listen": [self.router_endpoint], "connect": []}
        else:
            net = {"fleet": FLEET, "mode": "client", "connect": [self.router_endpoint]}
        net["extra_json5"] = dict(self.extra_json5)
        self.network_file(host).write_text(json.dumps(net, indent=2) + "\n")  # JSON is YAML

    def destroy(self) -> None:
        """Stop every process (SIGTERM, then SIGKILL), delete the namespaces and the state file."""
        for proc in reversed(self.procs):
            with contextlib.suppress(Exception):
                proc.stop()
        self.procs = []
        for host in [*HOSTS, "lan"]:
            _kill_namespace(self.ns(host))
        (STATE_DIR / f"{self.tag}.json").unlink(missing_ok=True)

    def partition(self, host: str) -> None:
        """Cut `host`'s link at the switch (its packets are lost, as with a pulled cable)."""
        _ip("-n", self.ns("lan"), "link", "set", self.veth(host, "s"), "down")

    def heal(self, host: str) -> None:
        """Put `host`'s link back."""
        _ip("-n", self.ns("lan"), "link", "set", self.veth(host, "s"), "up")

    # --- processes ---------------------------------------------------------------------------------
    def spawn(self, host: str, label: str, *cli: str, module: str = "spirob_fleet.cli") -> Proc:
        """Run `spirob-fleet CLI…` (or another module) on `host`, in its own folder, logging to a file."""
        log = self.dir(host) / f"{label}.log"
        env = {**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONPATH": str(ROOT)}
        argv = ["ip", "netns", "exec", self.ns(host), sys.executable, "-m", module, *cli]
        offset = log.stat().st_size if log.exists() else 0
        with open(log, "ab") as out:
            popen = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, cwd=self.dir(host), env=env,
                                     stdin=subprocess.DEVNULL)
        proc = Proc(host, label, popen, log, offset)
        self.procs.append(proc)
        return proc

    def run(self, host: str, *cli: str, timeout_s: float = 120.0) -> subprocess.CompletedProcess:
        """Run `spirob-fleet CLI…` on `host` to its end; its output as text."""
        env = {**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONPATH": str(ROOT)}
        argv = ["ip", "netns", "exec", self.ns(host), sys.executable, "-m", "spirob_fleet.cli", *cli]
        return subprocess.run(argv, capture_output=True, text=True, cwd=self.dir(host), env=env,
                              timeout=timeout_s, stdin=subprocess.DEVNULL)

    @property
    def config_dir(self) -> Path:
        """The fleet's credentials, made by the router host's `router` on first use. A real fleet copies
        each process's user file to its host; here the hosts share one disk, so all read this folder."""
        return self.base / "fleet-config"

    def net_args(self, host: str) -> tuple[str, ...]:
        return ("--network", str(self.network_file(host)), "--config-dir", str(self.config_dir))

    def wait_line(self, proc: Proc, text: str, timeout_s: float = 60.0) -> float:
        return wait_for(lambda: text in proc.output(), f"{proc.label} on {proc.host}", timeout_s,
                        proc=proc.popen, log_path=proc.log)

    def start_router(self) -> Proc:
        # --listen too: `router` puts its default listen endpoint over the file's (fixed by issue 17)
        proc = self.spawn("router", "router", "router", *self.net_args("router"),
                          "--listen", self.router_endpoint, "--devices", str(DEVICES))
        self.wait_line(proc, "router listening")
        return proc

    def start_agent(self, host: str, device: str, *extra: str) -> Proc:
        """A device's agent on `host`; cable groups on the bed's backend (pose mounts keep theirs)."""
        from spirob_fleet.device_config import DeviceKind, load_device_file

        path = DEVICES / f"{device}.yaml"
        backend = ("--backend", self.backend) if load_device_file(path).kind is DeviceKind.CABLE_GROUP else ()
        return self.spawn(host, device, "agent", str(path), *backend, "--runs-dir", str(self.runs_dir(host)),
                          "--record-on-host", *self.net_args(host), *extra)

    def start_drone(self) -> list[Proc]:
        """The drone's processes as `spirob-fleet up` starts them (vehicle sim + bridge); the drone
        area's CLI takes --zenoh-connect, not --network (its credentials need that flag, see README)."""
        from spirob_fleet.fleet.credentials import agent_user, user_file

        credentials = user_file(FLEET, agent_user("drone"), self.config_dir)
        zenoh = ("--fleet", FLEET, "--zenoh-connect", self.router_endpoint, "--credentials", str(credentials))
        drone = str(DEVICES / "drone.yaml")
        return [self.spawn("drone", "drone-sim", "drone", "sim", "--device", drone, *zenoh),
                self.spawn("drone", "drone-bridge", "drone", "bridge", "--device", drone, *zenoh)]

    def start_log_servers(self) -> list[Proc]:
        procs = [self.spawn(h, "logs-serve", "logs", "serve", "--runs-dir", str(self.runs_dir(h)),
                            "--host", name, *self.net_args(h)) for h, name in LOGS_HOST.items()]
        for proc in procs:
            self.wait_line(proc, "serving runs")
        return procs

    def start_fleet(self, *, drone: bool = True) -> None:
        """Router, log servers, drone processes and every agent; waits until each agent is ready."""
        self.start_router()
        self.start_log_servers()
        if drone:
            self.start_drone()
        agents = [self.start_agent(h, d) for h, devices in AGENTS.items() for d in devices]
        for proc in agents:
            self.wait_line(proc, "ready")

    def start_probe(self, host: str = "ops", period_s: float = 0.02) -> tuple[Proc, Path]:
        """A FleetClient on `host` writing what it sees to a JSON-lines file (tests/multihost/probe.py)."""
        from spirob_fleet.fleet.credentials import OPERATOR_USER, user_file

        out = self.dir(host) / "probe.jsonl"
        operator = user_file(FLEET, OPERATOR_USER, self.config_dir)
        proc = self.spawn(host, "probe", "--network", str(self.network_file(host)), "--out", str(out),
                          "--period-s", str(period_s), "--credentials", str(operator),
                          module="tests.multihost.probe")
        self.wait_line(proc, "probe ready")
        return proc, out

    def mission_argv(self, mission: Path) -> tuple[str, ...]:
        """`mission run` on the operator host, recording into its runs folder."""
        return ("mission", "run", str(mission), "--fleet", FLEET, "--runs-dir", str(self.runs_dir("ops")),
                "--devices", str(DEVICES), *self.net_args("ops"))

    def start_mission(self, mission: Path) -> Proc:
        return self.spawn("ops", f"mission-{mission.stem}", *self.mission_argv(mission))

    def latest_run(self) -> Path:
        runs = sorted(p for p in self.runs_dir("ops").iterdir() if p.is_dir())
        if not runs:
            raise NotReady(f"no run in {self.runs_dir('ops')}")
        return runs[-1]

    def pull(self, run: Path, timeout_s: float = 3.0) -> dict:
        """`logs pull RUN --json` on the operator host: what it fetched."""
        out = self.run("ops", "logs", "pull", run.name, "--runs-dir", str(self.runs_dir("ops")), "--json",
                       "--timeout-s", str(timeout_s), *self.net_args("ops"))
        lines = [ln for ln in out.stdout.splitlines() if ln.startswith("{")]
        if not lines:
            raise NotReady(f"logs pull printed nothing (code {out.returncode}): {out.stderr[-2000:]}")
        return json.loads(lines[-1])

    def agent(self, device: str) -> Proc:
        return next(p for p in self.procs if p.label == device and p.alive())

    def status(self, host: str = "ops", settle_s: float = 1.0) -> dict[str, dict]:
        """`spirob-fleet status --once --json` on `host`: device → its row."""
        out = self.run(host, "status", "--once", "--json", "--settle-s", str(settle_s), *self.net_args(host),
                       timeout_s=60)
        if out.returncode != 0:
            raise NotReady(f"status on {host} failed: {out.stderr[-2000:]}")
        lines = [ln for ln in out.stdout.splitlines() if ln.startswith("[")]
        return {row["device"]: row for row in json.loads(lines[-1])} if lines else {}

    def wait_devices(self, names: set[str], timeout_s: float = 60.0, host: str = "ops") -> float:
        """Wait until `status` on `host` lists every device in `names`; seconds it took."""
        return wait_for(lambda: names <= set(self.status(host)), f"devices {sorted(names)} in status",
                        timeout_s, poll_s=0.2)


def main(argv: list[str]) -> int:
    """`scripts/multihost up|down|status`: a bed in the foreground until Ctrl-C, or cleanup, or a list."""
    import argparse

    p = argparse.ArgumentParser(prog="scripts/multihost", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    up = sub.add_parser("up", help="build the bed, start the fleet, keep it until Ctrl-C (then tear down)")
    up.add_argument("--base", type=Path, default=Path("/tmp/spirob-multihost"), help="host folders go here")
    up.add_argument("--backend", default="ideal", help="cable groups' backend (ideal, sim)")
    up.add_argument("--no-drone", action="store_true", help="leave out the drone's vehicle sim and bridge")
    down = sub.add_parser("down", help="remove stale bed namespaces (smh-*) and their processes")
    down.add_argument("--all", action="store_true", help="also those of beds still running (tests, `up`)")
    sub.add_parser("status", help="list the bed namespaces and what runs in each")
    args = p.parse_args(argv)
    if args.command == "down":
        for f in STATE_DIR.glob("*.json") if args.all and STATE_DIR.is_dir() else []:
            f.unlink()
        print(f"removed: {', '.join(cleanup_stale()) or 'nothing'}")
        return 0
    if args.command == "status":
        names = [ln.split()[0] for ln in _ip("netns", "list", check=False).stdout.splitlines()
                 if ln.startswith(PREFIX + "-")]
        for ns in sorted(names):
            print(f"{ns}: pids {' '.join(_ip('netns', 'pids', ns, check=False).stdout.split()) or '-'}")
        print(f"{len(names)} namespace(s)" if names else "no bed is up")
        return 0
    reason = unavailable()
    if reason:
        print(f"cannot build the bed: {reason}", file=sys.stderr)
        return 2
    base = args.base / time.strftime("%Y%m%dT%H%M%S")
    bed = Bed(base, backend=args.backend)
    stop = {"now": False}
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    try:
        bed.create()
        bed.start_fleet(drone=not args.no_drone)
        print(f"bed {bed.tag} up in {base}; router {bed.router_endpoint}; e.g.\n"
              f"  ip netns exec {bed.ns('ops')} .venv/bin/spirob-fleet status"
              f" --network {bed.network_file('ops')}\n"
              "Ctrl-C tears it down.", flush=True)
        while not stop["now"]:
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        bed.destroy()
        print("bed torn down")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
