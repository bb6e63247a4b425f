"""Multi-host benchmark on the namespace bed (tests/multihost/bed.py): partitions, router restart, log route.

1. Partitions. For each length (2 s and 10 s by default) and device host `--trials` times: run
   tests/multihost/missions/hold_across.yaml from the operator host (drone_arm on the drone companion,
   planar_arm on the arm host, both driven), cut one device host's link (which host, and when in the
   hold, 0.5–3 s after it starts, are drawn from the seed), heal it, gather the run (`logs pull`).
   Figures per trial:
   - time to safe: the cut-off device's `watchdog` event (in its own recording, gathered afterwards;
     the bed's hosts share one clock) minus the moment the link went down;
   - time to rediscover: from the heal until a FleetClient on the operator host (tests/multihost/probe.py)
     sees the device alive with a sample sent after the heal;
   - samples lost in gathering: the device's samples in its host's own file minus those in the
     gathered file (and whether the two are equal byte for byte); the rate recorded during the cut
     over the rate in the 1 s before it (the agent goes on recording while cut off); samples short
     of the nominal rate around the cut (gaps over 1.5 periods: the agent loop's own jitter on a
     loaded machine shows here too, before the cut as during it);
   - the mission's outcome and reason, and "collateral": watchdog events of the driven device on the
     host that was NOT cut (a stall elsewhere makes it go safe too).
2. Router restart (`--restarts` times): stop the router process, wait 1 s, start it again; time to
   reconnect = from the new router listening until the probe sees every device with a fresh sample
   (the probe itself reconnects too), and from the stop.
3. The log route's cost (write locally, ship after the run): CPU % of the drone_arm agent (200 Hz, ideal
   backend) over 10 s driven without recording (`cmd drone_arm keepalive --hold-s 10`) and 10 s driven
   while recording (missions/record_hold.yaml), from /proc/<pid>/stat; bytes per second of its
   recording (= bytes on the wire when the run is pulled, plus Zenoh's framing); the pull's time.

Run:  sudo .venv/bin/python benchmarks/multihost.py [--seed N] [--trials 2] [--restarts 3]
Writes benchmarks/results/multihost.json and prints the figures. Needs root (network namespaces).
"""

from __future__ import annotations

import argparse
import os
import random
import sys
import tempfile
import time
from pathlib import Path
from statistics import median

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from spirob_fleet.provenance import write_result  # noqa: E402
from tests.multihost import figures  # noqa: E402
from tests.multihost.bed import Bed, unavailable  # noqa: E402

RESULT = ROOT / "benchmarks" / "results" / "multihost.json"
MISSIONS = ROOT / "tests" / "multihost" / "missions"
DEVICES = {"drone_arm", "planar_arm", "rigid_arm"}
CUT = {"drone": ("drone_arm", 200.0), "arms": ("planar_arm", 500.0)}
"""Host to cut → the mission's device on it and its telemetry rate (devices/*.yaml)."""
HOLD_START = "hold both"
"""hold_across prints this when its 14 s hold of both devices starts."""


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def partition_trial(bed: Bed, probe_file: Path, host: str, down_s: float, offset_s: float) -> dict:
    device, rate_hz = CUT[host]
    mission = bed.start_mission(MISSIONS / "hold_across.yaml")
    bed.wait_line(mission, HOLD_START, timeout_s=60)
    time.sleep(offset_s)
    t_down = time.time()
    bed.partition(host)
    time.sleep(down_s)
    bed.heal(host)
    t_up = time.time()
    mission.popen.wait(120)
    bed.wait_devices(DEVICES, timeout_s=60)
    time.sleep(0.5)
    run = bed.latest_run()
    pulled = bed.pull(run)
    import json

    result = json.loads((run / "mission_result.json").read_text())
    other = next(d for d, _ in CUT.values() if d != device)
    t_end = result["started_wall_s"] + result["duration_s"]  # after it, nothing drives the devices
    collateral = [round(e.wall_s - t_down, 3) for e in figures.events(run, other, "watchdog")
                  if t_down < e.wall_s < t_end]
    safe = [e for e in figures.events(run, device, "watchdog") if e.wall_s > t_down]
    early = [e for e in figures.events(run, device, "watchdog") if e.wall_s <= t_down]
    walls = figures.telemetry_wall_s(run, device)
    local = bed.runs_dir(host) / run.name / f"agent-{device}.rrd"
    around = walls[(walls > t_down - 0.5) & (walls < t_up + 0.5)]
    gaps = np.diff(around)
    return {
        "host": host, "device": device, "down_s": down_s, "offset_s": round(offset_s, 3),
        "time_to_safe_s": None if not safe else round(safe[0].wall_s - t_down, 3),
        "time_to_rediscover_s": figures.seen_again_s(figures.probe_lines(probe_file), device, t_up),
        "samples_lost_in_gathering": len(figures.telemetry_wall_s(local.parent, device)) - len(walls),
        "rate_hz_before_cut": round(float(((walls > t_down - 1) & (walls <= t_down)).sum()) / 1.0, 1),
        "rate_hz_during_cut": round(float(((walls > t_down) & (walls < t_up)).sum()) / (t_up - t_down), 1),
        "samples_short_of_nominal": figures.missing_samples(walls, rate_hz, t_down - 0.5, t_up + 0.5),
        "max_gap_s": round(float(gaps.max()), 4) if len(gaps) else None,
        "max_gap_at_s": round(float(around[int(gaps.argmax())] - t_down), 3) if len(gaps) else None,
        "samples_during_partition": int(((walls > t_down) & (walls < t_up)).sum()),
        "nominal_samples_during_partition": round(rate_hz * (t_up - t_down)),
        "gathered_equals_local": (run / local.name).read_bytes() == local.read_bytes(),
        "went_safe_before_the_cut": bool(early),
        "collateral_device": other, "collateral_watchdog_after_cut_s": collateral,
        "outcome": result["outcome"], "reason": result["reason"], "lost_devices": result["lost_devices"],
        "pulled_bytes": pulled["bytes"],
    }


def restart_trial(bed: Bed, probe_file: Path) -> dict:
    router = next(p for p in bed.procs if p.label == "router" and p.alive())
    t_stop = time.time()
    router.stop()
    bed.procs.remove(router)
    time.sleep(1.0)
    bed.start_router()
    t_listen = time.time()
    deadline = t_listen + 60
    back: dict[str, float | None] = {}
    while time.time() < deadline:
        lines = figures.probe_lines(probe_file)
        back = {d: figures.seen_again_s(lines, d, t_listen) for d in DEVICES}
        if all(v is not None for v in back.values()):
            break
        time.sleep(0.2)
    worst = max((v for v in back.values() if v is not None), default=None)
    return {"reconnect_after_listening_s": None if worst is None else round(worst, 3),
            "outage_from_stop_s": None if worst is None else round(t_listen - t_stop + worst, 3),
            "per_device_s": back}


def _cmd(bed: Bed, action: str, *options: str) -> None:
    out = bed.run("ops", "cmd", "drone_arm", *options, *bed.net_args("ops"), action)
    if out.returncode != 0:
        raise RuntimeError(f"cmd drone_arm {action}: {out.stdout[-500:]} {out.stderr[-500:]}")


def _cpu_pct(pid: int, run) -> float:
    cpu0, t0 = _cpu_s(pid), time.time()
    run()
    return 100 * (_cpu_s(pid) - cpu0) / (time.time() - t0)


def log_route_cost(bed: Bed, pairs: int, window_s: float = 8.0) -> dict:
    """The drone_arm agent's CPU driven without and with recording, in alternating windows."""
    agent = bed.agent("drone_arm")
    pid = agent.popen.pid
    without, with_rec, runs = [], [], []
    for _ in range(pairs):
        _cmd(bed, "activate")
        without.append(_cpu_pct(pid, lambda: _cmd(bed, "keepalive", "--hold-s", str(window_s))))
        _cmd(bed, "safe")
        mission = bed.start_mission(MISSIONS / "record_hold.yaml")
        bed.wait_line(mission, "> 1 wait", timeout_s=60)
        with_rec.append(_cpu_pct(pid, lambda: time.sleep(window_s)))
        mission.popen.wait(60)
        runs.append((bed.latest_run(), mission))
    run, mission = runs[-1]
    t_pull = time.time()
    pulled = bed.pull(run)  # already gathered by `mission run`: this one only lists
    list_s = time.time() - t_pull
    path = run / "agent-drone_arm.rrd"
    walls = figures.telemetry_wall_s(run, "drone_arm")
    span_s = float(walls[-1] - walls[0])
    gather = [ln for ln in mission.output().splitlines() if ln.startswith("logs:")]
    diffs = [w - o for w, o in zip(with_rec, without, strict=True)]
    return {"agent": "drone_arm", "telemetry_hz": 200, "backend": bed.backend, "window_s": window_s,
            "cpu_pct_driven_not_recording": [round(x, 2) for x in without],
            "cpu_pct_driven_recording": [round(x, 2) for x in with_rec],
            "cpu_pct_recording_cost_median": round(median(diffs), 2),
            "rrd_bytes": path.stat().st_size, "recorded_s": round(span_s, 3),
            "bytes_per_s": round(path.stat().st_size / span_s), "samples": len(walls),
            "pull_list_only_s": round(list_s, 3), "mission_gather_lines": gather,
            "second_pull": pulled}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seed", type=int, default=None, help="default: fresh, printed")
    p.add_argument("--trials", type=int, default=2, help="partitions per length and host")
    p.add_argument("--lengths", type=float, nargs="+", default=[2.0, 10.0], help="partition lengths, s")
    p.add_argument("--restarts", type=int, default=3)
    p.add_argument("--cpu-pairs", type=int, default=3, help="alternating 8 s windows without/with recording")
    args = p.parse_args()
    reason = unavailable()
    if reason:
        print(f"cannot run: {reason}", file=sys.stderr)
        return 2
    seed = args.seed if args.seed is not None else random.SystemRandom().randrange(2**31)
    print(f"seed {seed}")
    rng = random.Random(seed)
    with tempfile.TemporaryDirectory(prefix="spirob-mh-bench-") as tmp:
        bed = Bed(Path(tmp))
        try:
            bed.create()
            bed.start_fleet()
            bed.wait_devices(DEVICES)
            _, probe_file = bed.start_probe("ops")
            trials = []
            for down_s in args.lengths:
                hosts = [sorted(CUT)[i % len(CUT)] for i in range(args.trials * len(CUT))]
                rng.shuffle(hosts)  # each host cut `trials` times per length, in an order from the seed
                for host in hosts:
                    offset = rng.uniform(1.0, 3.0)
                    trial = partition_trial(bed, probe_file, host, down_s, offset)
                    print(f"partition {down_s:g} s of {host} at +{offset:.2f} s: safe after "
                          f"{trial['time_to_safe_s']} s, rediscovered {trial['time_to_rediscover_s']} s "
                          f"after the heal, {trial['samples_lost_in_gathering']} samples lost in gathering "
                          f"({trial['rate_hz_before_cut']} Hz recorded before the cut, "
                          f"{trial['rate_hz_during_cut']} Hz during it), mission "
                          f"{trial['outcome']}: {trial['reason']}", flush=True)
                    trials.append(trial)
            restarts = []
            for _ in range(args.restarts):
                restarts.append(restart_trial(bed, probe_file))
                print(f"router restart: reconnected {restarts[-1]['reconnect_after_listening_s']} s after "
                      f"listening ({restarts[-1]['outage_from_stop_s']} s after the stop)", flush=True)
                bed.wait_devices(DEVICES, timeout_s=60)
            cost = log_route_cost(bed, args.cpu_pairs)
        finally:
            bed.destroy()

    def summary(length: float) -> dict:
        ts = [t for t in trials if t["down_s"] == length]

        def med(key: str) -> float | None:
            values = [t[key] for t in ts if t[key] is not None]
            return round(median(values), 3) if values else None

        return {"trials": len(ts), "time_to_safe_s_median": med("time_to_safe_s"),
                "time_to_safe_s_max": max((t["time_to_safe_s"] or 0) for t in ts),
                "time_to_rediscover_s_median": med("time_to_rediscover_s"),
                "samples_lost_in_gathering_total": sum(t["samples_lost_in_gathering"] for t in ts),
                "recorded_rate_during_over_before_median": round(median(
                    t["rate_hz_during_cut"] / t["rate_hz_before_cut"] for t in ts), 3),
                "gathered_equals_local": all(t["gathered_equals_local"] for t in ts),
                "outcomes": sorted({t["outcome"] for t in ts}),
                "trials_naming_the_cut_device": sum(
                    t["device"] in t["reason"] or t["device"] in t["lost_devices"] for t in ts),
                "trials_with_collateral_safe": sum(bool(t["collateral_watchdog_after_cut_s"]) for t in ts)}

    result = {
        "seed": seed, "load_average": os.getloadavg()[0], "cores": os.cpu_count(),
        "watchdog_s": {"drone_arm": 0.5, "planar_arm": 0.5}, "keepalive_period_s": 0.1,
        "partitions": {f"{length:g}s": summary(length) for length in args.lengths},
        "partition_trials": trials, "router_restarts": restarts,
        "router_reconnect_s_median": round(median(r["reconnect_after_listening_s"] for r in restarts), 3)
        if restarts and all(r["reconnect_after_listening_s"] is not None for r in restarts) else None,
        "log_route": cost,
    }
    write_result(RESULT, result, indent=2)
    for name, s in result["partitions"].items():
        print(f"partition {name}: safe after {s['time_to_safe_s_median']} s (median, max "
              f"{s['time_to_safe_s_max']}), rediscovered {s['time_to_rediscover_s_median']} s after heal, "
              f"{s['samples_lost_in_gathering_total']} samples lost in the gathered logs, "
              f"recorded rate during/before "
              f"the cut {s['recorded_rate_during_over_before_median']}, outcomes {s['outcomes']}")
    print(f"router restart: reconnect {result['router_reconnect_s_median']} s after listening (median)")
    print(f"log route: drone_arm CPU {median(cost['cpu_pct_driven_not_recording']):.2f} % → "
          f"{median(cost['cpu_pct_driven_recording']):.2f} % recording at 200 Hz (medians; cost "
          f"{cost['cpu_pct_recording_cost_median']:+.2f} points); {cost['bytes_per_s'] / 1e3:.1f} kB/s "
          f"of recording (shipped once, after the run)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
