"""Logging benchmark: recorder overhead per agent at 1 kHz, and `logs show` on an hour-long 5-device run.

1. Overhead, measured two ways, each in one process with blocks alternating without and with a
   DeviceRecorder (one recorder kept open throughout) and the process CPU time of each block taken
   (time.process_time: every thread, rerun's writer threads included):
   a. the real DeviceAgent (spirob_fleet.fleet.agent) at telemetry_hz=1000 on the `ideal` backend
      of devices/planar_arm.yaml, publishing on a Zenoh peer session on loopback (no subscriber);
      the recorder is attached as `agent.recorder`, as the agent's `record` op does;
   b. a bare 1 kHz loop (paced by the wall clock) polling the same backend and encoding each state
      with the fleet codec, no Zenoh: the lightest loop there is, so the largest ratio.
   An unpaced loop also gives the recorder's cost per sample with no sleeping in between.
2. `logs show`. An hour of a 5-device fleet is written with the DeviceRecorder at each device's
   telemetry rate in simulated time (stamps and wall times advance 1/rate per sample, the loop runs
   as fast as it can), plus a mission file with a step a minute; then `summarize_run` (what `logs
   show` does) is timed in-process and `spirob-fleet logs show` as a subprocess.

Run:  .venv/bin/python benchmarks/logging_overhead.py [--quick] [--rate-hz 200] [--hours 1]
Writes benchmarks/results/logging_overhead.json and prints the figures.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import platform
import resource
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from spirob_fleet.backends.ideal import create as create_ideal
from spirob_fleet.cable.models import (
    CableCommand,
    CableInfo,
    CableLimits,
    CableMode,
    CableReading,
    GroupInfo,
    GroupState,
    Lifecycle,
)
from spirob_fleet.device_config import load_device_file
from spirob_fleet.fleet import codec
from spirob_fleet.provenance import write_result
from spirob_fleet.recording.device import FLUSH_INTERVAL_S
from spirob_fleet.recording.recorder import DeviceRecorder, MissionRecorder
from spirob_fleet.recording.runs import Run
from spirob_fleet.recording.summary import format_summary, summarize_run

ROOT = Path(__file__).resolve().parent.parent
RESULT = ROOT / "benchmarks" / "results" / "logging_overhead.json"


def _tasks() -> set[int]:
    return {int(t) for t in os.listdir("/proc/self/task")}


def _tasks_cpu_ns(tids: set[int]) -> int:
    """CPU time (ns, from /proc/self/task/<tid>/schedstat) of these threads of this process."""
    total = 0
    for t in tids:
        with contextlib.suppress(OSError), open(f"/proc/self/task/{t}/schedstat") as f:  # may be gone
            total += int(f.read().split()[0])
    return total


def _ideal_backend():
    config = load_device_file(ROOT / "devices" / "planar_arm.yaml").model_copy(update={"backend": "ideal"})
    backend = create_ideal(config)
    backend.activate()
    backend.command([CableCommand(cable=c.name, mode=CableMode.SPEED, setpoint=-0.01) for c in config.cables])
    return backend


def _paced_loop(backend, recorder_box: list, t_backend0: float, seconds: float, rate_hz: float) -> int:
    """The bare 1 kHz loop for `seconds` (recorder_box[0] is the recorder or None); returns late ticks."""
    period = 1.0 / rate_hz
    start = time.perf_counter()
    late = 0
    for i in range(int(seconds * rate_hz)):
        delay = start + i * period - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        elif delay < -period:
            late += 1
        wall = time.time()
        state = backend.poll(t_backend0 + i * period)
        codec.encode_state(state, i, wall)
        rec = recorder_box[0]
        if rec is not None:
            rec.state(state, wall)
    return late


class Blocks:
    """Per-block CPU of the process, of the loop's thread and of rerun's threads, by recorder off/on."""

    def __init__(self, loop_tid: int, rerun_tids: set[int]) -> None:
        self.loop_tid, self.rerun_tids = loop_tid, rerun_tids
        self.rows: list[dict] = []

    def measure(self, mode: str, run_block) -> None:
        """Run one block (run_block() returns the samples it made) and record its CPU per sample."""
        p0, l0, r0 = time.process_time_ns(), _tasks_cpu_ns({self.loop_tid}), _tasks_cpu_ns(self.rerun_tids)
        n = run_block()
        row = {"mode": mode, "samples": n,
               "process_us": (time.process_time_ns() - p0) / n / 1e3,
               "loop_thread_us": (_tasks_cpu_ns({self.loop_tid}) - l0) / n / 1e3,
               "rerun_threads_us": (_tasks_cpu_ns(self.rerun_tids) - r0) / n / 1e3}
        self.rows.append(row)
        print(f"  block {len(self.rows):2d} {mode:>7} recorder: {n} samples, CPU per sample: process "
              f"{row['process_us']:6.1f} µs, loop thread {row['loop_thread_us']:6.1f} µs, "
              f"rerun threads {row['rerun_threads_us']:5.2f} µs", flush=True)

    def result(self) -> dict:
        """Medians by mode, the recorder's cost per sample and the overhead ratios."""
        keys = ("process_us", "loop_thread_us", "rerun_threads_us")
        med = {m: {k: float(np.median([r[k] for r in self.rows if r["mode"] == m])) for k in keys}
               for m in ("without", "with")}
        rec_us = (med["with"]["loop_thread_us"] - med["without"]["loop_thread_us"]
                  + med["with"]["rerun_threads_us"])
        return {"blocks": self.rows, "median": med,
                "recorder_cpu_us_per_sample": rec_us,
                "overhead_ratio": rec_us / med["without"]["process_us"],
                "overhead_ratio_process": (med["with"]["process_us"] - med["without"]["process_us"])
                / med["without"]["process_us"]}


def bench_agent_overhead(run_dir: Path, block_s: float, blocks: int, rate_hz: float) -> dict:
    """The DeviceAgent at rate_hz on a Zenoh peer, blocks alternating recorder off/on."""
    from spirob_fleet.backends import create_backend
    from spirob_fleet.fleet.agent import DeviceAgent
    from spirob_fleet.fleet.network import FleetNetwork, ZenohMode, open_session

    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    sock.close()
    config = load_device_file(ROOT / "devices" / "planar_arm.yaml").model_copy(update={"backend": "ideal"})
    session = open_session(FleetNetwork(mode=ZenohMode.PEER, listen=(f"tcp/127.0.0.1:{port}",), connect=()))
    rec = None
    try:
        agent = DeviceAgent(config, create_backend(config), session, telemetry_hz=rate_hz)
        with agent:
            before = _tasks()
            rec = DeviceRecorder(run_dir, "bench-agent", agent.backend.info, log_changes=False)
            meter = Blocks(agent._thread.native_id, _tasks() - before)
            time.sleep(0.5)

            def block() -> int:
                seq0 = agent.seq
                time.sleep(block_s)
                return agent.seq - seq0

            for b in range(blocks):
                mode = "without" if b % 2 == 0 else "with"
                agent.recorder = rec if mode == "with" else None
                meter.measure(mode, block)
            agent.recorder = None
            overruns = agent.overruns
    finally:
        if rec is not None:
            rec.close()
        session.close()
    return {"rate_hz": rate_hz, "block_s": block_s, "agent_overruns": overruns, **meter.result()}


def bench_overhead(run_dir: Path, block_s: float, blocks: int, rate_hz: float) -> dict:
    """The bare loop, blocks alternating recorder off/on; then unpaced cost per sample."""
    backend = _ideal_backend()
    before = _tasks()
    rec = DeviceRecorder(run_dir, "bench-overhead", backend.info)
    meter = Blocks(threading.get_native_id(), _tasks() - before)
    box: list = [None]
    late = 0
    try:
        for b in range(blocks):
            mode = "without" if b % 2 == 0 else "with"
            box[0] = rec if mode == "with" else None

            def block(b: int = b) -> int:
                nonlocal late
                late += _paced_loop(backend, box, b * block_s, block_s, rate_hz)
                return int(block_s * rate_hz)

            meter.measure(mode, block)
        # unpaced: the recorder's own cost per sample, no sleep in the loop
        t = blocks * block_s
        states = [backend.poll(t + i * 1e-3) for i in range(20000)]
        c0 = time.process_time()
        for i, s in enumerate(states):
            codec.encode_state(s, i, 0.0)
        base = (time.process_time() - c0) / len(states)
        c0 = time.process_time()
        w0 = time.time()
        for i, s in enumerate(states):
            codec.encode_state(s, i, 0.0)
            rec.state(s, w0 + i * 1e-3)
        rec.flush()
        withrec = (time.process_time() - c0) / len(states)
    finally:
        rec.close()
        backend.close()
    return {"rate_hz": rate_hz, "block_s": block_s, "late_ticks": late, **meter.result(),
            "unpaced_cpu_us_per_sample_without": base * 1e6, "unpaced_cpu_us_per_sample_with": withrec * 1e6,
            "recorder_cpu_us_per_sample_unpaced": (withrec - base) * 1e6}


def unpaced_ratio(agent: dict, bare: dict) -> float:
    """The recorder's unpaced cost per sample over the agent's CPU per sample without it."""
    return bare["recorder_cpu_us_per_sample_unpaced"] / agent["median"]["without"]["process_us"]


def _device_infos() -> list[tuple[GroupInfo, int]]:
    """Five devices like the fleet's: (info, cables)."""
    spec = [("planar_arm", 2), ("drone_arm", 3), ("rigid_arm_gripper", 3), ("array_gripper", 4),
            ("spare_arm", 2)]
    return [(GroupInfo(device=name, kind="cable_group", reports_temperature=True,
                       cables=tuple(CableInfo(name=f"c{i}", limits=CableLimits()) for i in range(n))), n)
            for name, n in spec]


def write_fleet_hour(runs_dir: Path, rate_hz: float, hours: float) -> tuple[Path, dict]:
    """An hour (or `hours`) of 5 devices at rate_hz in simulated time, and the mission's steps."""
    start = 1.8e9
    duration = 3600.0 * hours
    infos = _device_infos()
    run = Run.create(runs_dir, wall_s=start, mission="fleet_hour", devices=tuple(i.device for i, _ in infos))
    rid = run.manifest.recording_id
    n = int(duration * rate_hz)
    gen = {}
    t_all = time.perf_counter()
    for info, n_cables in infos:
        t0 = time.perf_counter()
        modes = (CableMode.POSITION,) * n_cables
        setpoints = tuple(0.1 * k for k in range(n_cables))
        active = Lifecycle.ACTIVE
        with DeviceRecorder(run.dir, rid, info) as rec:
            for i in range(n):
                t = i / rate_hz
                base = 5.0 + 4.0 * math.sin(0.01 * t)
                cables = tuple(CableReading(0.1 + 0.001 * k, 0.0, base + k, 0.3, 30.0)
                               for k in range(n_cables))
                rec.state(GroupState(t, active, modes, setpoints, cables), start + t)
                if i % int(60 * rate_hz) == int(30 * rate_hz):
                    rec.event("contact", "c0: current over threshold", start + t, {"cable": "c0"})
                if i % max(1, n // 10) == 0:
                    print(f"  {info.device}: {100 * i / n:3.0f} %", end="\r", flush=True, file=sys.stderr)
        gen[info.device] = time.perf_counter() - t0
        print(f"  {info.device}: {n} samples written in {gen[info.device]:.1f} s", flush=True)
    with MissionRecorder(run.dir, rid, "fleet_hour") as m:
        for k in range(int(duration // 60)):
            m.step_started(f"step{k:03d}", "grasp", start + 60 * k, devices=("drone_arm",))
            m.step_finished(f"step{k:03d}", "success" if k % 5 else "failure", start + 60 * k + 42,
                            {"peak_tension_n": 9.0})
    run.finish("success", start + duration)
    size = sum(p.stat().st_size for p in run.dir.glob("*.rrd"))
    return run.dir, {"samples_per_device": n, "rate_hz": rate_hz, "duration_s": duration,
                     "generate_s": time.perf_counter() - t_all, "generate_s_per_device": gen,
                     "run_bytes": size}


def bench_show(runs_dir: Path, rate_hz: float, hours: float) -> dict:
    """Write the fleet hour, then time `logs show` in-process and as the CLI."""
    run_dir, info = write_fleet_hour(runs_dir, rate_hz, hours)
    t0, c0 = time.perf_counter(), time.process_time()
    s = summarize_run(run_dir)
    text = format_summary(s)
    in_process, in_process_cpu = time.perf_counter() - t0, time.process_time() - c0
    assert len(s.devices) == 5 and all(d.samples == info["samples_per_device"] for d in s.devices)
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "spirob_fleet.cli", "logs", "show", run_dir.name,
                           "--runs-dir", str(runs_dir)], capture_output=True, text=True)
    cli = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cli_cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr)
    peaks = {d.device: round(max(p.tension_n for p in d.peaks), 3) for d in s.devices}
    return {**info, "show_in_process_s": in_process, "show_in_process_cpu_s": in_process_cpu,
            "show_cli_s": cli, "show_cli_cpu_s": cli_cpu, "load_average_after_show": os.getloadavg(),
            "show_lines": len(text.splitlines()),
            "peak_tension_n": peaks, "steps": len(s.steps)}


def main() -> int:
    """Run both benchmarks, write the JSON, print the figures."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="short blocks and 6 minutes of fleet")
    ap.add_argument("--rate-hz", type=float, default=200.0, help="telemetry rate of the fleet hour")
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--keep", type=Path, default=None, help="write the fleet run here and keep it")
    ap.add_argument("--blocks", type=int, default=16, help="alternating blocks per overhead measurement")
    ap.add_argument("--block-s", type=float, default=2.0, help="seconds per block")
    args = ap.parse_args()
    hours = 0.1 if args.quick else args.hours
    block_s, blocks = (1.0, 4) if args.quick else (args.block_s, args.blocks)
    tmp = Path(tempfile.mkdtemp(prefix="spirob-bench-logging-"))
    try:
        print(f"overhead: {blocks} blocks of {block_s} s at 1 kHz, alternating without/with the recorder")
        agent = bench_agent_overhead(tmp / "agent", block_s, blocks, 1000.0)
        over = bench_overhead(tmp / "overhead", block_s, blocks, 1000.0)
        print(f"fleet run: 5 devices, {hours} h at {args.rate_hz:g} Hz (simulated time)")
        show = bench_show(args.keep or tmp / "runs", args.rate_hz, hours)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    result = {
        "benchmark": "logging", "when_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                    "load_average_at_end": os.getloadavg(),
                    "note": "2 cores shared with other helpers' work: figures are under load"},
        "quick": args.quick, "flush_interval_s": FLUSH_INTERVAL_S, "agent_overhead": agent,
        "bare_loop_overhead": over, "logs_show": show,
        "unpaced_recorder_over_agent_ratio": unpaced_ratio(agent, over),
        "goals": {"overhead_ratio_below": 0.10, "logs_show_below_s": 10.0},
        "note": "overhead_ratio = recorder CPU per sample (the loop thread's extra CPU with the recorder "
                "+ rerun's writer threads, from /proc schedstat, block medians) / process CPU per sample "
                "without it; overhead_ratio_process = difference of process CPU block medians (noisier: "
                "other work shares the 2 cores)",
        "met": {"agent_overhead": agent["overhead_ratio"] < 0.10,
                "bare_loop_overhead": over["overhead_ratio"] < 0.10,
                "logs_show": show["show_cli_s"] < 10.0, "logs_show_cpu": show["show_cli_cpu_s"] < 10.0},
    }
    RESULT.parent.mkdir(parents=True, exist_ok=True)
    write_result(RESULT, result, indent=2)
    for label, a in (("DeviceAgent", agent), ("bare loop", over)):
        m = a["median"]
        print(f"\n{label} at 1 kHz (block medians): process {m['without']['process_us']:.1f} -> "
              f"{m['with']['process_us']:.1f} µs CPU per sample ({a['overhead_ratio_process']:+.1%}); "
              f"loop thread {m['without']['loop_thread_us']:.1f} -> {m['with']['loop_thread_us']:.1f} µs, "
              f"rerun threads +{m['with']['rerun_threads_us']:.2f} µs: "
              f"recorder {a['recorder_cpu_us_per_sample']:.1f} µs = "
              f"{a['overhead_ratio']:.1%} overhead")
    o = over
    print(f"unpaced: recorder costs {o['recorder_cpu_us_per_sample_unpaced']:.2f} µs CPU per sample "
          f"(loop {o['unpaced_cpu_us_per_sample_without']:.2f} -> "
          f"{o['unpaced_cpu_us_per_sample_with']:.2f} µs)")
    print(f"recorder's unpaced cost over the agent's CPU per sample: {unpaced_ratio(agent, over):.1%}")
    print(f"fleet hour: {show['samples_per_device']} samples/device, {show['run_bytes'] / 1e6:.0f} MB, "
          f"written in {show['generate_s']:.0f} s; logs show: {show['show_in_process_s']:.2f} s in-process "
          f"({show['show_in_process_cpu_s']:.2f} s CPU), {show['show_cli_s']:.2f} s as CLI "
          f"({show['show_cli_cpu_s']:.2f} s CPU; load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores)")
    print(f"goals: agent overhead < 10 %: {'met' if result['met']['agent_overhead'] else 'NOT met'}; "
          f"bare loop < 10 %: {'met' if result['met']['bare_loop_overhead'] else 'NOT met'}; "
          f"logs show < 10 s: {'met' if result['met']['logs_show'] else 'NOT met'}")
    print(f"wrote {RESULT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
