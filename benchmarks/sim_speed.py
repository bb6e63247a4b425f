"""Real-time factor of each simulated device at dt = 1 ms, against the bare MuJoCo step of the same model.

For each device (planar 2-cable arm, drone arm, 6-arm gripper, micro gripper) the backend runs a
motion (a cable pulled in speed mode, or the sliders moved) through `poll()` at the device's
telemetry rate, as its agent drives it:
motor firmware, spools, sensors and all. Interleaved with it, chunk by chunk, the bare
`mujoco.mj_step` runs the same model from the same state with none of our Python (see `measure`).
overhead = our time / bare time.

Writes benchmarks/results/sim_speed.json and prints the figures. Numbers depend on the machine's load
(2 cores, other work running): best of `--repeat` runs.
"""

from __future__ import annotations

import sys
from pathlib import Path

# benchmarks/logging.py (another benchmark) would shadow the standard library's logging module
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]

import argparse  # noqa: E402
import os  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

ROOT = _HERE.parent
sys.path.insert(0, str(ROOT))

from spirob_fleet.backends.sim import create  # noqa: E402
from spirob_fleet.cable import CableCommand, CableMode  # noqa: E402
from spirob_fleet.device_config import load_device_file  # noqa: E402
from spirob_fleet.provenance import write_result  # noqa: E402

DEVICES = ("planar_arm", "drone_arm", "array_gripper", "micro_gripper")
RESULT = ROOT / "benchmarks" / "results" / "sim_speed.json"


def _start_motion(group) -> None:
    group.poll(0.0)
    if group.info.read_only:
        group.set_sliders([-0.002, 0.001])
        return
    group.activate()
    first = group.info.cables[0].name
    commands = [CableCommand(cable=first, mode=CableMode.SPEED, setpoint=-0.02)]
    commands += [CableCommand(cable=c.name, mode=CableMode.RELAXED) for c in group.info.cables[1:]]
    group.command(commands)


def ticks_per_poll_for(poll_hz: float) -> int:
    """Motor ticks between two polls."""
    return max(1, round(1000.0 / poll_hz))


class _CtrlLog:
    """A 'drive' stepped after the real one: copies the controls it set, tick by tick."""

    def __init__(self, data: mujoco.MjData, rows: int) -> None:
        self.ctrl = data.ctrl
        self.rows = np.zeros((rows, data.ctrl.shape[0]))
        self.count = 0

    def step(self, dt_s: float) -> None:
        """Record this tick's controls."""
        del dt_s
        self.rows[self.count] = self.ctrl
        self.count += 1

    def rebind(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Follow a recompiled model."""
        del model
        self.ctrl = data.ctrl


def measure(device: str, sim_s: float, poll_hz: float | None, chunk_ticks: int) -> dict:
    """Our RTF through poll(), and the bare mj_step's on the same model, in interleaved chunks.

    Each chunk first copies the world's state into a second MjData (untimed), then runs `chunk_ticks`
    of ours through poll() (timed; a last "drive" copies each tick's controls into a log, which
    counts against us), then replays the same ticks with bare `mj_step` from the copied state and the
    logged controls (timed; the one ctrl copy a replay needs). Both halves of a chunk see the same
    machine load and the same trajectory. Reported: the ratio of the sums, and the median of the
    per-chunk ratios (robust to load spikes from other jobs on the machine).
    """
    config = load_device_file(ROOT / "devices" / f"{device}.yaml")
    poll_hz = poll_hz or config.telemetry_hz
    group = create(config)
    try:
        _start_motion(group)
        world = group.world
        model = world.model
        bare = mujoco.MjData(model)
        log = _CtrlLog(world.data, chunk_ticks + ticks_per_poll_for(poll_hz))
        world.drives.append(log)
        ticks_per_poll = ticks_per_poll_for(poll_hz)
        ours_s = bare_s = 0.0
        ratios = []
        contacts = 0
        ticks = 0
        sub = world.substeps
        step = mujoco.mj_step
        t = 0.0
        perf = time.perf_counter
        while ticks < sim_s * 1000:
            mujoco.mj_copyData(bare, model, world.data)
            log.count = 0
            wall0 = perf()
            for _ in range(chunk_ticks // ticks_per_poll):
                t += ticks_per_poll * 0.001
                group.poll(t)
            ours_chunk = perf() - wall0
            ours_s += ours_chunk
            n = round(world.time_s * 1000) - ticks
            contacts += world.data.ncon * n
            rows = log.rows
            ctrl = bare.ctrl
            wall0 = perf()
            for k in range(n):
                ctrl[:] = rows[k]
                step(model, bare, sub)
            bare_chunk = perf() - wall0
            bare_s += bare_chunk
            ratios.append(ours_chunk / bare_chunk)
            ticks += n
        return {
            "sim_s": ticks / 1000,
            "poll_hz": poll_hz,
            "ticks": ticks,
            "substeps": sub,
            "bodies": int(model.nbody),
            "dofs": int(model.nv),
            "mean_contacts": contacts / max(ticks, 1),
            "ours_rtf": ticks / 1000 / ours_s,
            "bare_rtf": ticks / 1000 / bare_s,
            "ours_us_per_tick": ours_s / ticks * 1e6,
            "bare_us_per_tick": bare_s / ticks * 1e6,
            "overhead_ratio": ours_s / bare_s,
            "overhead_ratio_median_chunk": float(np.median(ratios)),
        }
    finally:
        group.close()


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark for every device; print and write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-s", type=float, default=3.0, help="simulated seconds per device")
    parser.add_argument("--poll-hz", type=float, default=None,
                        help="how often the agent polls (default: the device file's telemetry_hz)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--chunk-ticks", type=int, default=100)
    parser.add_argument("--devices", nargs="*", default=list(DEVICES))
    args = parser.parse_args(argv)
    results = {}
    for device in args.devices:
        runs = [measure(device, args.sim_s, args.poll_hz, args.chunk_ticks) for _ in range(args.repeat)]
        best = min(runs, key=lambda r: r["overhead_ratio"])  # the least disturbed run
        best["overhead_ratios_all_runs"] = [round(r["overhead_ratio"], 3) for r in runs]
        results[device] = best
        print(f"{device:14s} ours {best['ours_rtf']:7.1f}x real time "
              f"({best['ours_us_per_tick']:6.1f} us/tick)  "
              f"bare mj_step {best['bare_rtf']:7.1f}x ({best['bare_us_per_tick']:6.1f} us/tick)  "
              f"overhead {best['overhead_ratio']:.2f}x "
              f"(median chunk {best['overhead_ratio_median_chunk']:.2f}x)  "
              f"contacts {best['mean_contacts']:.1f}", flush=True)
    out = {
        "benchmark": "sim_speed",
        "dt_s": 0.001,
        "poll_hz": args.poll_hz,
        "repeat": args.repeat,
        "machine": {"python": platform.python_version(), "mujoco": mujoco.__version__,
                    "cpus": os.cpu_count(), "load_avg_at_end": os.getloadavg(),
                    "note": "figures depend on the machine's load (see load_avg_at_end)"},
        "goals": {"overhead_ratio_max": 1.25, "planar_arm_rtf_min": 10.0},
        "devices": results,
    }
    RESULT.parent.mkdir(parents=True, exist_ok=True)
    write_result(RESULT, out, indent=2)
    print(f"wrote {RESULT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
