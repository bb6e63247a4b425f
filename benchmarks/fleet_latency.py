"""Fleet latency and throughput: command round trip vs bare Zenoh, 5 agents × 1 kHz, liveliness loss.

Run: `.venv/bin/python benchmarks/fleet_latency.py [--quick]`. Everything goes through one embedded
router on loopback, as a deployed fleet does (agents and clients in client mode); agents run in their
own processes. Writes benchmarks/results/fleet_latency.json and prints the figures.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from spirob_fleet.cable.models import CableMode, CableReading, GroupState, Lifecycle  # noqa: E402
from spirob_fleet.fleet import codec  # noqa: E402
from spirob_fleet.fleet.client import FleetClient  # noqa: E402
from spirob_fleet.fleet.network import FleetNetwork, ZenohMode, open_session  # noqa: E402
from spirob_fleet.provenance import write_result  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results" / "fleet_latency.json"
BARE_KEY = "bench/bare/cmd"
CLK_TCK = os.sysconf("SC_CLK_TCK")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, math.ceil(q * len(ordered)) - 1)]


def summary_ms(values_s: list[float]) -> dict[str, float]:
    ms = [v * 1e3 for v in values_s]
    return {
        "n": len(ms),
        "p50_ms": round(statistics.median(ms), 4),
        "p99_ms": round(percentile(ms, 0.99), 4),
        "mean_ms": round(statistics.fmean(ms), 4),
        "max_ms": round(max(ms), 4),
    }


def bare_server(endpoint: str) -> None:
    """A bare zenoh-python queryable that answers every query with a fixed ack-sized payload."""
    session = open_session(FleetNetwork(connect=(endpoint,)))
    reply = json.dumps(
        {
            "ok": True,
            "device": "bare",
            "op": "keepalive",
            "id": None,
            "lifecycle": "active",
            "result": {"armed": False},
        }
    ).encode()
    q = session.declare_queryable(BARE_KEY, lambda query: query.reply(query.key_expr, reply))
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *a: stop.set())
    print("ready", flush=True)
    try:
        while not stop.wait(0.2):
            pass
    finally:
        q.undeclare()
        session.close()


def agent_proc(endpoint: str, device_file: Path, *extra: str) -> subprocess.Popen:
    cmd = [
        sys.executable,
        "-m",
        "spirob_fleet.cli",
        "agent",
        str(device_file),
        "--connect",
        endpoint,
        "--backend",
        "ideal",
        "--insecure",  # its embedded router is open
        *extra,
    ]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.wait(10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def device_file(tmp: Path, name: str, hz: float) -> Path:
    data = yaml.safe_load((ROOT / "devices" / "planar_arm.yaml").read_text())
    data.update(name=name, telemetry_hz=hz, backend="ideal")
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def bench_round_trip(endpoint: str, tmp: Path, n: int, progress, hz: float = 200.0) -> dict[str, Any]:
    """Command round trip through the agent vs a bare get/reply, in alternating blocks."""
    import zenoh

    procs = [
        agent_proc(endpoint, device_file(tmp, "rt_arm", 200.0)),
        subprocess.Popen(
            [sys.executable, __file__, "--bare-server", endpoint], stdout=subprocess.PIPE, text=True
        ),
    ]
    try:
        procs[1].stdout.readline()
        with FleetClient.connect(FleetNetwork(connect=(endpoint,))) as client:
            client.wait_for_devices(["rt_arm"], timeout_s=30)
            client.activate("rt_arm")
            bare = client._session.declare_querier(BARE_KEY, target=zenoh.QueryTarget.ALL, timeout=2.0)
            times: dict[str, list[float]] = {"bare": [], "keepalive": [], "cables": []}

            def one_bare() -> None:
                replies = list(bare.get(payload=b'{"op":"keepalive"}'))
                if not replies or replies[0].ok is None:
                    raise RuntimeError("bare queryable did not answer")

            def one_keepalive() -> None:
                client.command("rt_arm", "keepalive")

            sp = [-0.01]

            def one_cables() -> None:
                sp[0] = -sp[0]
                client.set_cable("rt_arm", "left", "position", -0.05 + sp[0])

            calls = {"bare": one_bare, "keepalive": one_keepalive, "cables": one_cables}
            for fn in calls.values():  # warm-up
                for _ in range(50):
                    fn()
            blocks = 10
            for b in range(blocks):
                for name, fn in calls.items():
                    for _ in range(n // blocks):
                        t0 = time.perf_counter()
                        fn()
                        times[name].append(time.perf_counter() - t0)
                progress(f"round trip block {b + 1}/{blocks}")
            client.deactivate("rt_arm")
            bare.undeclare()
    finally:
        stop(procs)
    out = {k: summary_ms(v) for k, v in times.items()}
    out["ratio_p50_keepalive_vs_bare"] = round(out["keepalive"]["p50_ms"] / out["bare"]["p50_ms"], 3)
    out["ratio_p50_cables_vs_bare"] = round(out["cables"]["p50_ms"] / out["bare"]["p50_ms"], 3)
    out["ratio_p99_cables_vs_bare"] = round(out["cables"]["p99_ms"] / out["bare"]["p99_ms"], 3)
    return out


def bench_telemetry(endpoint: str, tmp: Path, n_agents: int, hz: float, window_s: float, progress) -> dict:
    """n agents at `hz` each: delivered rate, loss from sequence gaps, CPU per agent process."""
    names = [f"tm_arm{i}" for i in range(n_agents)]
    procs = [agent_proc(endpoint, device_file(tmp, n, hz)) for n in names]
    try:
        with FleetClient.connect(FleetNetwork(connect=(endpoint,))) as client:
            client.wait_for_devices(names, timeout_s=60)
            time.sleep(2.0)  # let every process settle
            start = {
                n: (client.stats[n].received, client.stats[n].lost, client.stats[n].last_seq) for n in names
            }
            cpu0 = [cpu_s(p.pid) for p in procs]
            own0 = time.process_time()
            t0 = time.perf_counter()
            time.sleep(window_s)
            t1 = time.perf_counter()
            cpu1 = [cpu_s(p.pid) for p in procs]
            own1 = time.process_time()
            end = {
                n: (client.stats[n].received, client.stats[n].lost, client.stats[n].last_seq) for n in names
            }
            progress("telemetry window done")
    finally:
        stop(procs)
    per = []
    span = t1 - t0
    for i, n in enumerate(names):
        received = end[n][0] - start[n][0]
        lost = end[n][1] - start[n][1]
        sent = end[n][2] - start[n][2]
        per.append(
            {
                "device": n,
                "received": received,
                "sent": sent,
                "lost": lost,
                "rate_hz": round(received / span, 1),
                "sent_rate_hz": round(sent / span, 1),
                "cpu_percent": round(100 * (cpu1[i] - cpu0[i]) / span, 1),
            }
        )
    total_lost = sum(p["lost"] for p in per)
    total_sent = sum(p["sent"] for p in per)
    return {
        "agents": n_agents,
        "target_hz": hz,
        "window_s": round(span, 2),
        "per_agent": per,
        "min_rate_hz": min(p["rate_hz"] for p in per),
        "mean_rate_hz": round(statistics.fmean(p["rate_hz"] for p in per), 1),
        "lost_total": total_lost,
        "loss_fraction": round(total_lost / max(1, total_sent), 6),
        "mean_cpu_percent_per_agent": round(statistics.fmean(p["cpu_percent"] for p in per), 1),
        "client_cpu_percent": round(100 * (own1 - own0) / span, 1),
    }


def bench_liveliness(endpoint: str, tmp: Path, repeats: int, progress) -> dict:
    """SIGKILL an agent; time until the client sees its liveliness token gone."""
    latencies = []
    with FleetClient.connect(FleetNetwork(connect=(endpoint,))) as client:
        gone: dict[str, float] = {}
        event = threading.Event()

        def on_alive(device: str, alive: bool, t: float) -> None:
            if not alive:
                gone[device] = t
                event.set()

        client.on_alive(on_alive)
        for i in range(repeats):
            name = f"kill_arm{i}"
            proc = agent_proc(endpoint, device_file(tmp, name, 200.0))
            try:
                client.wait_for_devices([name], timeout_s=60)
                event.clear()
                t_kill = time.perf_counter()
                os.kill(proc.pid, signal.SIGKILL)
                if not event.wait(5.0) or name not in gone:
                    raise RuntimeError(f"{name}: liveliness loss not seen within 5 s")
                latencies.append(gone[name] - t_kill)
            finally:
                proc.wait()
            progress(f"kill {i + 1}/{repeats}: {latencies[-1] * 1e3:.2f} ms")
    return summary_ms(latencies) | {"goal_ms": 100.0}


def bench_codec(n: int) -> dict:
    """Encode + decode of one 2-cable state: the struct codec vs JSON."""
    state = GroupState(
        1.0,
        Lifecycle.ACTIVE,
        (CableMode.POSITION, CableMode.SPEED),
        (-0.1, 0.01),
        (CableReading(-0.1, 0.0, 50.0, 1.0, 30.0), CableReading(-0.05, 0.01, 25.0, 0.5, 29.0)),
    )
    out = {}
    for name, enc, dec in [
        ("struct", codec.encode_state, codec.decode_state),
        ("json", codec.encode_state_json, json.loads),
    ]:
        payload = enc(state, 1, 2.0)
        t0 = time.perf_counter()
        for _ in range(n):
            enc(state, 1, 2.0)
        t1 = time.perf_counter()
        for _ in range(n):
            dec(payload)
        t2 = time.perf_counter()
        out[name] = {
            "bytes": len(payload),
            "encode_us": round((t1 - t0) / n * 1e6, 2),
            "decode_us": round((t2 - t1) / n * 1e6, 2),
        }
    out["note"] = "json decode here is json.loads only (no GroupState built), so it flatters JSON"
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer samples (a smoke run)")
    parser.add_argument("--bare-server", metavar="ENDPOINT", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.bare_server:
        bare_server(args.bare_server)
        return 0
    n_rt = 1000 if args.quick else 5000
    window_s = 5.0 if args.quick else 10.0

    def progress(msg: str) -> None:
        print(f"  … {msg}", file=sys.stderr, flush=True)

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = open_session(FleetNetwork(mode=ZenohMode.ROUTER, listen=(endpoint,), connect=()))
    try:
        with tempfile.TemporaryDirectory() as tmp_name:
            tmp = Path(tmp_name)
            results = {
                "machine": {
                    "cpus": os.cpu_count(),
                    "python": platform.python_version(),
                    "load_avg_at_start": os.getloadavg(),
                    "note": "2-core machine shared with other sessions' work: figures are under load",
                },
                "topology": "client → embedded router → agent process, all on tcp/127.0.0.1",
                "codec": bench_codec(20000),
            }
            progress("codec done")
            results["round_trip"] = bench_round_trip(endpoint, tmp, n_rt, progress)
            results["telemetry"] = bench_telemetry(endpoint, tmp, 5, 1000.0, window_s, progress)
            results["liveliness_loss"] = bench_liveliness(endpoint, tmp, 3 if args.quick else 5, progress)
            results["machine"]["load_avg_at_end"] = os.getloadavg()
    finally:
        router.close()
    rt, tm, lv = results["round_trip"], results["telemetry"], results["liveliness_loss"]
    results["goals"] = {
        "round_trip_within_1.5x_bare_p50": rt["ratio_p50_cables_vs_bare"] <= 1.5,
        "round_trip_p50_below_0.5_ms": rt["cables"]["p50_ms"] < 0.5,
        "round_trip_p99_below_2_ms": rt["cables"]["p99_ms"] < 2.0,
        "telemetry_1khz_no_loss": tm["lost_total"] == 0 and tm["min_rate_hz"] >= 990.0,
        "liveliness_loss_below_100_ms": lv["max_ms"] < 100.0,
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    write_result(RESULTS, results, indent=2)
    print(f"codec (2 cables): struct {results['codec']['struct']}  json {results['codec']['json']}")
    print("round trip (ms)          p50      p99      max")
    for k in ("bare", "keepalive", "cables"):
        print(f"  {k:<20} {rt[k]['p50_ms']:8.3f} {rt[k]['p99_ms']:8.3f} {rt[k]['max_ms']:8.3f}")
    print(f"  ratio p50 cables/bare {rt['ratio_p50_cables_vs_bare']}, p99 {rt['ratio_p99_cables_vs_bare']}")
    print(
        f"telemetry: {tm['agents']} agents × {tm['target_hz']:g} Hz over {tm['window_s']} s: "
        f"min rate {tm['min_rate_hz']} Hz, mean {tm['mean_rate_hz']} Hz, lost {tm['lost_total']} "
        f"({tm['loss_fraction']:.2e}), CPU/agent {tm['mean_cpu_percent_per_agent']} %, "
        f"client CPU {tm['client_cpu_percent']} %"
    )
    for p in tm["per_agent"]:
        print(
            f"  {p['device']}: {p['rate_hz']} Hz received, {p['sent_rate_hz']} Hz sent, lost {p['lost']}, "
            f"CPU {p['cpu_percent']} %"
        )
    print(
        f"liveliness loss after SIGKILL: p50 {lv['p50_ms']:.2f} ms, max {lv['max_ms']:.2f} ms (n={lv['n']})"
    )
    print("goals:", json.dumps(results["goals"]))
    print(f"wrote {RESULTS.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
