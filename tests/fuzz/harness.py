"""Run fuzzed payloads against real agents over Zenoh, and fuzzed mission files through `mission
validate`, and count what came back. Shared by tests/fuzz (small counts) and benchmarks/fuzz.py."""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from spirob_fleet.backends import create_backend
from spirob_fleet.device_config import load_device_file
from spirob_fleet.errors import COMMAND_ERRORS
from spirob_fleet.fleet.agent import DeviceAgent
from spirob_fleet.fleet.keys import FleetKeys
from spirob_fleet.fleet.network import FleetNetwork, ZenohMode, open_session
from tests.fuzz.generators import all_ops, mission_files, payloads

ROOT = Path(__file__).resolve().parents[2]
DEVICES = ROOT / "devices"
REPLY_TIMEOUT_S = 5.0
"""A reply later than this counts as silence (the agents answer in about a millisecond)."""


@dataclass
class OpOutcome:
    """What the payloads of one op got back."""

    sent: int = 0
    acks: int = 0
    typed_errors: int = 0
    silent: int = 0
    failures: list[str] = field(default_factory=list)
    """Replies that are neither a valid ack nor a typed error (or an agent_failure: a bug)."""
    codes: dict[str, int] = field(default_factory=dict)
    latencies_s: list[float] = field(default_factory=list)


class _Tracebacks(logging.Handler):
    """Counts log records that carry an exception (an agent's unforeseen failure)."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.records: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        if record.exc_info:
            self.records.append(f"{record.name}: {record.getMessage()}")


class _Recorder:
    def __init__(self, run_dir: str, recording_id: str, info: object) -> None:
        Path(run_dir).mkdir(parents=True, exist_ok=True)
        (Path(run_dir) / f"{recording_id}.txt").write_text("x")

    def state(self, state: Any, wall_s: float) -> None: ...

    def event(self, *args: Any) -> None: ...

    def close(self) -> None: ...


@contextmanager
def fuzz_fleet(tmp: Path, scene_backend: str = "ideal") -> Iterator[tuple[Any, dict[str, DeviceAgent]]]:
    """A router, planar_arm (backend `scene_backend`) and rigid_arm (mount_sim) agents, and a raw session."""
    from tests.conftest import free_port

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = open_session(FleetNetwork(mode=ZenohMode.ROUTER, listen=(endpoint,), connect=()))
    net = FleetNetwork(connect=(endpoint,))
    sessions = [open_session(net), open_session(net)]
    raw = open_session(net)
    agents: dict[str, DeviceAgent] = {}
    try:
        served = [("planar_arm", scene_backend), ("rigid_arm", "mount_sim")]
        for session, (name, backend) in zip(sessions, served, strict=True):
            config = load_device_file(DEVICES / f"{name}.yaml").model_copy(
                update={"backend": backend, "watchdog_s": 60.0})
            agents[name] = DeviceAgent(config, create_backend(config), session, recorder_factory=_Recorder,
                                       runs_dir=tmp / "runs").start()
        time.sleep(0.3)
        yield raw, agents
    finally:
        for agent in agents.values():
            agent.close()
        for s in [raw, *sessions]:
            s.close()
        router.close()


def _query(raw: Any, key: str, payload: bytes) -> tuple[list[Any], float]:
    t0 = time.perf_counter()
    replies = list(raw.get(key, payload=payload, timeout=REPLY_TIMEOUT_S))
    return replies, time.perf_counter() - t0


def _take_lease(raw: Any, key: str, token: str | None = None) -> str | None:
    """Renew the fuzzer's lease (or take a new one when it lapsed or was released)."""
    for lease in ([token] if token else []) + [None]:
        request = {"op": "drive", "holder": "fuzzer", "lease_s": 60.0, **({"lease": lease} if lease else {})}
        replies, _ = _query(raw, key, json.dumps(request).encode())
        ok = [r.ok for r in replies if r.ok is not None]
        if ok:
            return json.loads(ok[0].payload.to_bytes())["result"]["lease"]
    return None


def fuzz_ops(raw: Any, agents: dict[str, DeviceAgent], per_op: int, seed: int,
             keys: FleetKeys | None = None) -> dict[str, OpOutcome]:
    """Send `per_op` payloads of every op (move to rigid_arm, the rest to planar_arm); classify replies."""
    keys = keys or FleetKeys()
    catcher = _Tracebacks()
    logging.getLogger("spirob_fleet").addHandler(catcher)
    leases = {name: _take_lease(raw, keys.cmd(name)) for name in agents}
    out: dict[str, OpOutcome] = {}
    try:
        for op in all_ops():
            device = "rigid_arm" if op == "move" else "planar_arm"
            key = keys.cmd(device)
            outcome = out[op] = OpOutcome()
            for payload in payloads(op, per_op, seed, lambda d=device: leases[d]):
                replies, elapsed = _query(raw, key, payload)
                outcome.sent += 1
                outcome.latencies_s.append(elapsed)
                _classify(outcome, replies, payload, device)
                if op in ("release", "drive") or b'"leased"' in b"".join(_payload(r) for r in replies):
                    # keep driving (most payloads need the lease): renew it, or take it again
                    leases[device] = _take_lease(raw, key, leases[device])
    finally:
        logging.getLogger("spirob_fleet").removeHandler(catcher)
    if catcher.records:
        out.setdefault("_logged", OpOutcome()).failures += catcher.records
    return out


def _payload(reply: Any) -> bytes:
    sample = reply.ok if reply.ok is not None else reply.err
    return sample.payload.to_bytes()


def _classify(outcome: OpOutcome, replies: list[Any], payload: bytes, device: str) -> None:
    if len(replies) != 1:
        outcome.silent += not replies
        if replies:
            outcome.failures.append(f"{len(replies)} replies to {payload[:80]!r}")
        return
    reply = replies[0]
    try:
        data = json.loads(_payload(reply))
    except ValueError:
        text = _payload(reply)[:80]
        if text.strip().lower() == b"timeout":
            outcome.silent += 1
        else:
            outcome.failures.append(f"not JSON: {text!r} for {payload[:80]!r}")
        return
    if reply.ok is not None:
        if data.get("ok") is True and data.get("device") == device and isinstance(data.get("result"), dict):
            outcome.acks += 1
        else:
            outcome.failures.append(f"malformed ack {data} for {payload[:80]!r}")
        return
    code = data.get("code")
    typed = code in COMMAND_ERRORS and code != "agent_failure"
    if typed and data.get("message") and data.get("device") == device:
        outcome.typed_errors += 1
        outcome.codes[code] = outcome.codes.get(code, 0) + 1
    else:
        outcome.failures.append(f"{code}: {data.get('message')} for {payload[:80]!r}")


def agents_alive(raw: Any, agents: dict[str, DeviceAgent], keys: FleetKeys | None = None) -> dict[str, bool]:
    """Whether each agent still holds its liveliness token, publishes telemetry and answers `info`."""
    keys = keys or FleetKeys()
    alive = {str(r.ok.key_expr).split("/")[2] for r in raw.liveliness().get(keys.all("alive"), timeout=2.0)
             if r.ok is not None}
    out = {}
    for name, agent in agents.items():
        seq = agent.seq
        time.sleep(0.3)
        replies, _ = _query(raw, keys.cmd(name), b'{"op": "info"}')
        out[name] = name in alive and agent.seq > seq and len(replies) == 1 and replies[0].ok is not None
    return out


@dataclass
class MissionOutcome:
    """What `mission validate` said of the fuzzed files."""

    files: int = 0
    ok: int = 0
    refused: int = 0
    crashes: list[str] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)


def fuzz_missions(tmp: Path, count: int, seed: int) -> MissionOutcome:
    """Validate `count` fuzzed mission files one by one; anything but problems or ok is a crash."""
    from spirob_fleet.commands.mission import _validate_one
    from spirob_fleet.mission.device_checks import load_devices

    devices, _ = load_devices(DEVICES)
    folder = tmp / "missions"
    folder.mkdir(parents=True, exist_ok=True)
    outcome = MissionOutcome()
    for name, content in mission_files(sorted((ROOT / "missions").glob("*.yaml")), count, seed):
        path = folder / name
        path.write_bytes(content)
        t0 = time.perf_counter()
        try:
            problems, _ = _validate_one(path, devices)
        except BaseException as exc:  # anything escaping is what this looks for
            outcome.crashes.append(f"{name}: {exc!r}")
        else:
            if problems:
                outcome.refused += 1
            else:
                outcome.ok += 1
        outcome.seconds.append(time.perf_counter() - t0)
        outcome.files += 1
    return outcome
