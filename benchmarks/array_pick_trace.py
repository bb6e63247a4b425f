"""One array pick cycle traced tick by tick: the gripper opening, the arms reaching, the object moving.

Why: array_pick.py's result file says in which phase an object was lost, not how. This runs the
benchmark's own trial (the same object, jitter and step as `array_pick.py --seed S`, its first trial
of the (arms, object) pair) through the mission engine on a fleet that samples after every 10 ms tick:
the process's CPU time, the object's position, the arms' normal contact force on it, the arm tips
(lowest height and mean distance from the mount's axis), the lowest point of any arm, and both
cables' length and tension.
It answers, per phase (the step's `phase_s`):

- `open_settled_s`: when the opening cable stopped moving after the open command (it moved less
  than SETTLED_M over SETTLED_S), against `descend_end_s`, when the mount reached grasp height:
  the descent must not reach the object before the arms are open;
- `object_raised_by_curl_m`: how far the curl alone lifted the object off the table (a scoop);
- `object_lag_m` through the lift (where a loss in the lift happens), and contact at every tick;
- `cpu_s_by_phase`: what each phase cost (the grasping phases against the free approach).

Run:  .venv/bin/python benchmarks/array_pick_trace.py --object tennis_ball [--arms 6] [--seed N]
Writes benchmarks/results/array_pick_trace_<object>.json and prints the summary and a coarse timeline.
"""

from __future__ import annotations

import importlib.util
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("array_pick", ROOT / "benchmarks" / "array_pick.py")
assert _spec is not None and _spec.loader is not None
array_pick = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(array_pick)  # puts the project root on sys.path

from spirob_fleet.mission.local import LocalFleet  # noqa: E402
from spirob_fleet.provenance import write_result  # noqa: E402

SETTLED_M, SETTLED_S = 0.0005, 0.1
SAVED_EVERY_S = 0.05
"""The result file keeps every 5th sample (the summary is computed on all of them)."""
PHASES = ("approach", "descend", "curl", "lift", "check", "carry", "hover", "release")


class TracingFleet(LocalFleet):
    """The local fleet, sampling the gripper and the watched object after every tick."""

    def __init__(self, configs: list[Any], watch: str, arms: int) -> None:
        super().__init__(configs)
        self.watch, self.arms, self.samples = watch, arms, []

    def sleep(self, duration_s: float) -> None:
        super().sleep(duration_s)
        poses = self.object_poses("array_gripper")
        name = next((k for k in poses if k.startswith(self.watch)), None)
        if name is None:
            return
        mount = self.state("rigid_arm").position_m
        points = np.asarray(self.body_points("array_gripper"))
        tips = points[:: len(points) // self.arms]  # tip first, arms one after another
        state, names = self.state("array_gripper"), self.cable_names("array_gripper")
        self.samples.append({
            "t_s": round(self.now_s(), 3), "cpu_s": round(time.process_time(), 3),
            "object_m": [round(float(v), 4) for v in poses[name][0]],
            "mount_z_m": round(mount[2], 4),
            "contact_n": round(self.contact_force_n("array_gripper", name), 3),
            "tip_z_min_m": round(float(tips[:, 2].min()), 4),
            "tip_r_mean_m": round(float(np.hypot(tips[:, 0] - mount[0], tips[:, 1] - mount[1]).mean()), 4),
            "arm_z_min_m": round(float(points[:, 2].min()), 4),
            "cables": {n: [round(c.length_m, 4), round(c.tension_n, 2)]
                       for n, c in zip(names, state.cables, strict=True)}})


def phase_ends_s(phase_s: dict[str, float], start_s: float) -> dict[str, float]:
    """Each phase's end on the mission clock, from the step's per-phase durations."""
    ends, t = {}, start_s
    for phase in PHASES:
        if phase in phase_s:
            t += phase_s[phase]
            ends[phase] = round(t, 3)
    return ends


def open_settled_s(samples: list[dict[str, Any]], start_s: float) -> float | None:
    """When the opening (outer) cable stopped moving after the open (within SETTLED_M over SETTLED_S)."""
    lengths = [(s["t_s"], s["cables"]["outer"][0]) for s in samples]
    for i, (t, length) in enumerate(lengths):
        later = [v for u, v in lengths[i:] if u <= t + SETTLED_S]
        if t > start_s + SETTLED_S and max(later) - min(later) < SETTLED_M and abs(length) > SETTLED_M:
            return round(t - start_s, 3)
    return None


def summary(samples: list[dict[str, Any]], ends: dict[str, float], start_s: float) -> dict[str, Any]:
    """The figures the module's docstring lists."""
    def at(t: float) -> dict[str, Any]:
        return min(samples, key=lambda s: abs(s["t_s"] - t))

    rest_z = samples[0]["object_m"][2]
    out: dict[str, Any] = {"phase_end_s": ends, "open_settled_s": open_settled_s(samples, start_s)}
    begin, cpu_by_phase = start_s, {}
    for phase, end in ends.items():
        ticks = [s["cpu_s"] for s in samples if begin < s["t_s"] <= end]
        cpu_by_phase[phase] = round(ticks[-1] - ticks[0], 2) if len(ticks) > 1 else 0.0
        begin = end
    out["cpu_s_by_phase"] = cpu_by_phase
    if "descend" in ends:
        d = at(ends["descend"])
        before_curl = [s for s in samples if s["t_s"] <= ends["descend"]]
        out.update(descend_end_s=round(ends["descend"] - start_s, 3),
                   tips_at_descend_end_z_m=d["tip_z_min_m"], tips_at_descend_end_r_m=d["tip_r_mean_m"],
                   touched_before_curl=any(s["contact_n"] > 0 for s in before_curl),
                   object_moved_before_curl_m=round(math.dist(d["object_m"], samples[0]["object_m"]), 4))
    if "curl" in ends:
        out["object_raised_by_curl_m"] = round(at(ends["curl"])["object_m"][2] - rest_z, 4)
    if "lift" in ends and "curl" in ends:
        c = at(ends["curl"])
        lift = [s for s in samples if ends["curl"] < s["t_s"] <= ends["lift"] + 0.5]
        lags = [(s["mount_z_m"] - c["mount_z_m"]) - (s["object_m"][2] - c["object_m"][2]) for s in lift]
        out["object_lag_max_in_lift_m"] = round(max(lags, default=0.0), 4)
        out["contact_lost_in_lift"] = any(s["contact_n"] == 0 for s in lift)
    return out


def main() -> int:
    """Trace one pick, print the summary, write the JSON."""
    args = array_pick.one_trial_args(__doc__.splitlines()[0], "tennis_ball")
    rng = array_pick.pair_rng(args.seed, args.arms, args.object)
    configs = array_pick.fleet_configs(args.arms, array_pick.circle_radius_m(args.arms))
    started = time.process_time()
    with TracingFleet(configs, args.object, args.arms) as fleet:
        pick = array_pick.run_object(fleet, args.object, 1, rng, args.arms)
        samples = fleet.samples
    cpu_s = time.process_time() - started
    [row] = pick["picks"]
    # the approach starts the tick before the mount first moves
    start_s = next(s["t_s"] for s in samples if s["mount_z_m"] != samples[0]["mount_z_m"]) - 0.02
    out = {"benchmark": "array_pick_trace", "object": args.object, "arms": args.arms, "seed": args.seed,
           "pick_step": array_pick.PICK, "pick": row, "cpu_s": round(cpu_s, 1),
           "summary": summary(samples, phase_ends_s(row["phase_s"] or {}, start_s), start_s),
           "samples_every_s": SAVED_EVERY_S, "samples": samples[::round(SAVED_EVERY_S / 0.01)]}
    print(f"{row['status']}: {row['message']}")
    for key, value in out["summary"].items():
        print(f"  {key}: {value}")
    for s in samples[::25]:
        print(f"  t {s['t_s']:6.2f} object z {s['object_m'][2]:.3f} mount z {s['mount_z_m']:.3f} contact "
              f"{s['contact_n']:6.2f} N tips z>={s['tip_z_min_m']:.3f} r~{s['tip_r_mean_m']:.3f} "
              f"cables {s['cables']}")
    write_result(args.out or ROOT / "benchmarks" / "results" / f"array_pick_trace_{args.object}.json", out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
