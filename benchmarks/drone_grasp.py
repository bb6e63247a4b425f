"""The drone's hover-and-grasp chain on simulated time: hover, whip, grasp, climb 1 m, put down, release.

Each trial is a fresh drone_arm (MuJoCo, devices/drone_arm.yaml) under the built-in vehicle's
dynamics (drone/dynamics.py: its position controller, Ornstein-Uhlenbeck gusts and the estimator's
wandering error) on one simulated clock (drone/sim_time.py, LocalFleet), with the barrel on a fixed
pad. The trial is drawn from the run's seed, over the whole stated range:
- the hover start: uniform 0.08–0.35 m south of the handle and ±0.10 m across it (the drone hovers
  there, `clear_m` above the grasp height, when the step starts);
- the drone's position estimate wanders with 2 cm (1σ) and the barrel's position is read through a
  perception source with 2 cm (1σ) of fresh noise per reading;
- gusts: the wind's 1σ uniform in 0–1 m/s;
- the barrel's yaw ±20° about the mission's (its handle across the whip).
The chain: the mission's `whip_grasp` step through the MissionEngine; then climb 1 m (the barrel must
rise ≥ 0.8 m with it), fly back down to the grasp's height, and fly the mission's own put-down steps
(its `set_down`, which lowers until the curl cables feel the pad take the weight, the release and the
let-go), then climb away 0.5 m (the barrel must stand on the pad: within 5 cm of it, upright within
TIPPED_DEG). A trial succeeds when every stage does.

    .venv/bin/python benchmarks/drone_grasp.py                    # 50 trials, a fresh seed (printed)
    .venv/bin/python benchmarks/drone_grasp.py --seed 7 --trials 20 --workers 2
    .venv/bin/python benchmarks/drone_grasp.py --seed 7 --trials 20 --first 12   # its trials 12-19 only
    .venv/bin/python benchmarks/drone_grasp.py --seed 7 --trials 12 --out a.json  # … and 0-11 alongside
    .venv/bin/python benchmarks/drone_grasp.py --merge a.json b.json              # one result of both

Prints each trial and the rate; writes benchmarks/results/drone_grasp_SEED.json (one per seed; --out
names another) with the versions.
"""

from __future__ import annotations

import sys
from pathlib import Path

# benchmarks/logging.py (another benchmark) would shadow the standard library's `logging` module
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import os  # noqa: E402
import secrets  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from spirob_fleet.provenance import write_result  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "missions" / "drone_hover_grasp.yaml"
RESULT = ROOT / "benchmarks" / "results" / "drone_grasp.json"
"""Where --merge writes by default; a run writes default_out(seed, first), one file per seed."""

ARM = "drone_arm"
HANDLE_NORTH_M = 3.14
"""The barrel's position in the mission's scene (north of the take-off point)."""
STAGES = ("grasp", "climb", "set_down", "release", "done")
"""Where a trial ended: the whip_grasp step failed, the barrel did not rise with the climb, the put-down
steps failed, the barrel did not stand on the pad after the release, or every stage succeeded."""
TIPPED_DEG = 20.0
"""After the release the barrel stands: its axis within this of vertical (on its side it is at 90°)."""
CARRY_SPEED_M_S = 0.3
"""Climb, put-down and climb-away speed with the barrel in the arm."""


def default_out(seed: int, first: int = 0) -> Path:
    """A run's result file when --out is not given: one per seed (and per part), so that a second
    run does not overwrite the first one's trials."""
    part = f"_from{first}" if first else ""
    return RESULT.with_name(f"drone_grasp_{seed}{part}.json")


def draw_trials(seed: int, n: int) -> list[dict[str, Any]]:
    """The trials of one run, each from the run's seed (uniform over the stated ranges)."""
    rng = np.random.default_rng(seed)
    return [{"trial": i, "seed": int(rng.integers(2**31)),
             "south_m": float(rng.uniform(0.08, 0.35)), "across_m": float(rng.uniform(-0.10, 0.10)),
             "gust_m_s": float(rng.uniform(0.0, 1.0)), "barrel_yaw_deg": float(rng.uniform(-20.0, 20.0)),
             "noise_m": 0.02} for i in range(n)]


def _mission() -> tuple[dict[str, Any], dict[str, Any]]:
    """The mission file's scene and its whip_grasp step (the benchmark flies the mission's own step)."""
    import yaml

    raw = yaml.safe_load(MISSION.read_text())
    step = next(s for s in raw["steps"] if s.get("type") == "whip_grasp")
    return raw, step


def _put_down_steps(raw: dict[str, Any]) -> list[dict[str, Any]]:
    """The mission's put-down: from its `set_down` step to the next flight (the release, the let-go)."""
    steps = raw["steps"]
    first = next(i for i, s in enumerate(steps) if s.get("type") == "set_down")
    last = next((i for i in range(first + 1, len(steps)) if steps[i].get("type") == "drone"), len(steps))
    return steps[first:last]


def trial(job: dict[str, Any]) -> dict[str, Any]:
    """One hover-and-grasp on simulated time; returns the outcome of every stage."""
    from spirob_fleet.device_config import load_device_file
    from spirob_fleet.drone.dynamics import Multirotor
    from spirob_fleet.drone.frames import tilt_deg
    from spirob_fleet.drone.sim_time import SimTimeDrone
    from spirob_fleet.mission.engine import MissionEngine
    from spirob_fleet.mission.local import LocalFleet
    from spirob_fleet.mission.spec import MissionSpec, WhipGraspStep

    raw, step = _mission()
    step = {**step, "target_error_m": job["noise_m"]}  # the perception source below
    rng = np.random.default_rng(job["seed"])
    scene = [dict(o) for o in raw["scene"][ARM]]
    barrel = next(o for o in scene if o["kind"] == "barrel")
    yaw = math.radians(90.0 + job["barrel_yaw_deg"])
    barrel["quat_wxyz"] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    north, east, up = barrel["position_m"][1], barrel["position_m"][0], barrel["position_m"][2]
    parsed = WhipGraspStep.model_validate(step)
    start = (north - job["south_m"], east + job["across_m"], -(parsed.above_m + parsed.clear_m))
    vehicle = Multirotor(seed=job["seed"], gust_m_s=job["gust_m_s"], position_noise_m=job["noise_m"])
    drone = SimTimeDrone(vehicle, start)

    class Perceived(LocalFleet):
        """The scene's poses as a camera gives them: each reading with fresh noise of `noise_m` (1σ)."""

        def object_poses(self, device: str) -> dict[str, Any]:
            poses = super().object_poses(device)
            sigma = job["noise_m"]
            return {k: (tuple(np.add(p, rng.normal(0.0, sigma, 3))), q) for k, (p, q) in poses.items()}

    out: dict[str, Any] = {**job, "stage": "grasp"}
    t0, cpu0 = time.perf_counter(), time.process_time()
    spec = MissionSpec.model_validate({"name": "drone_grasp_trial", "scene": {ARM: scene},
                                       "steps": [{"type": "activate", "devices": [ARM]}, step]})
    with Perceived([load_device_file(ROOT / "devices" / f"{ARM}.yaml")], vehicles={"drone": drone}) as fleet:
        result = MissionEngine(spec, fleet, drones={"drone": drone}).run()
        grasp = result.records("whip_grasp")[0].measured
        out["attempts"] = grasp.get("attempt_count")
        out["grasp"] = result.outcome
        out["reason"] = result.reason
        out["empty_curl_length_m"] = grasp.get("empty_curl_length_m")
        truth = fleet.backends[ARM]

        def barrel_z() -> float:
            return float(truth.object_poses()["barrel"][0][2])

        def fly(dn: float, dd: float, settle_s: float = 1.0) -> None:
            """A leg flown at CARRY_SPEED_M_S: the target moves along it (as a pilot carrying a load
            does; one 1 m step target starts the position loop at 1.2 m/s and jerks the load)."""
            n, e, d = drone.target.position_ned_m
            point = (n + dn, e, d + dd)
            legs = max(1, math.ceil(math.hypot(dn, dd) / (CARRY_SPEED_M_S * 0.1)))
            for k in range(1, legs + 1):
                drone.set_position_target_ned(n + dn * k / legs, e, d + dd * k / legs, 0.0)
                fleet.sleep(0.1)
            for _ in range(3000):
                fleet.sleep(0.01)
                if math.dist(drone.state().position_ned_m, point) < 0.05:
                    break
            fleet.sleep(settle_s)

        if result.outcome == "success":
            z0 = barrel_z()
            fly(0.0, -1.0)
            out["climb_rise_m"] = round(barrel_z() - z0, 4)
            if out["climb_rise_m"] < 0.8:
                out["stage"] = "climb"
            else:
                fly(0.0, 1.0)  # back to the grasp's height, over where it was
                out["carried_z_m"] = round(barrel_z(), 4)
                put_down = MissionSpec.model_validate({"name": "drone_grasp_put_down",
                                                       "steps": _put_down_steps(raw)})
                down = MissionEngine(put_down, fleet, drones={"drone": drone}).run()
                set_down = down.records("set_down")[0]
                out["set_down"] = {"status": set_down.status, "message": set_down.message,
                                   **{k: v for k, v in set_down.measured.items() if k != "held_ned_m"}}
                out["put_down_z_m"] = round(barrel_z(), 4)
                if down.outcome != "success":
                    out["stage"] = "set_down"
                    out["reason"] = down.reason
                else:
                    fly(0.0, -0.5)
                    pose = truth.object_poses()["barrel"]
                    out["after_release_z_m"] = round(float(pose[0][2]), 4)
                    out["after_release_tilt_deg"] = round(tilt_deg(pose[1]), 1)
                    standing = (abs(out["after_release_z_m"]) <= 0.05
                                and out["after_release_tilt_deg"] <= TIPPED_DEG)
                    out["stage"] = "done" if standing else "release"
        out["sim_s"] = round(fleet.now_s(), 2)
    out["success"] = out["stage"] == "done"
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    out["cpu_s"] = round(time.process_time() - cpu0, 1)
    keys = ("offset_m", "target_readings", "whip_error_m", "contact", "contact_curl_length_m", "held",
            "curl_length_m", "hang_length_m", "sim_peak_contact_n", "sim_tip_off_base_m")
    out["whips"] = []
    for a in grasp.get("attempts", []):
        whip = {k: a.get(k) for k in keys}
        base = a.get("sim_base_enu_m")  # evidence: the arm's top unit (truth) south of the handle
        whip["sim_true_standoff_m"] = None if base is None else round(north - base[1], 4)
        whip["sim_true_across_m"] = None if base is None else round(base[0] - east, 4)
        whip["sim_true_above_m"] = None if base is None else round(base[2] - up, 4)  # step: above_m
        out["whips"].append(whip)
    return out



def _write(out: Path, seed: int, planned: int, results: list[dict[str, Any]], **extra: Any) -> None:
    """The run's figures so far (rewritten after every trial)."""
    ok = sum(r["success"] for r in results)
    cpu = sorted(r["cpu_s"] for r in results)
    write_result(out, {
        "benchmark": "drone_grasp", "seed": seed, "planned_trials": planned, "trials": len(results),
        "succeeded": ok, "rate": ok / max(1, len(results)),
        "cpu_s_per_trial": {"mean": round(sum(cpu) / max(1, len(cpu)), 1),
                            "median": cpu[len(cpu) // 2] if cpu else None, "max": cpu[-1] if cpu else None},
        "held_by_cables": sum(r["grasp"] == "success" for r in results),
        "stages": {stage: sum(r["stage"] == stage for r in results) for stage in STAGES},
        **extra, "results": results}, quiet=True)


def merge(parts: list[Path], out: Path) -> int:
    """One seed's trials, run in parts (`--trials K` for 0…K-1, `--first K` for the rest), as one result:
    every trial once, 0…n-1 without a gap, all from one seed; the parts' commits and versions kept."""
    loaded = []
    for part in parts:
        try:
            loaded.append(json.loads(part.read_text()))
        except (OSError, ValueError) as exc:
            raise SystemExit(f"drone_grasp --merge: cannot read {part}: {exc}") from None
    seeds = {d.get("seed") for d in loaded}
    if len(seeds) != 1:
        raise SystemExit(f"drone_grasp --merge: the parts are of different seeds {sorted(map(str, seeds))}")
    by_trial: dict[int, dict[str, Any]] = {}
    for d in loaded:
        for r in d.get("results", []):
            if r["trial"] in by_trial:
                raise SystemExit(f"drone_grasp --merge: trial {r['trial']} is in more than one part")
            by_trial[r["trial"]] = r
    missing = sorted(set(range(max(by_trial, default=-1) + 1)) - set(by_trial))
    if not by_trial or missing:
        raise SystemExit(f"drone_grasp --merge: trials missing: {missing or 'all'}")
    results = [by_trial[k] for k in sorted(by_trial)]
    seed = seeds.pop()
    _write(out, seed, len(results), results,
           parts=[{"file": str(p), "commit": d.get("commit"), "versions": d.get("versions"),
                   "trials": sorted(r["trial"] for r in d.get("results", []))}
                  for p, d in zip(parts, loaded, strict=True)])
    ok = sum(r["success"] for r in results)
    print(f"merged {len(parts)} parts: rate {ok}/{len(results)} = {100 * ok / len(results):.0f} % "
          f"(seed {seed})")
    print(f"wrote {out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=None, help="default: a fresh one (printed)")
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--workers", type=int, default=2, choices=(1, 2))
    parser.add_argument("--first", type=int, default=0,
                        help="run the seed's trials from this one on (the rest of a run split across "
                             "processes or hosts: each trial is drawn from the seed, not from the order)")
    parser.add_argument("--out", type=Path, default=None,
                        help="default: benchmarks/results/drone_grasp_SEED[_fromFIRST].json "
                             "(--merge: drone_grasp.json)")
    parser.add_argument("--merge", nargs="+", type=Path, metavar="PART",
                        help="write the result files of one seed's parts as one (to --out), and exit")
    args = parser.parse_args(argv)
    if args.merge:
        return merge(args.merge, args.out or RESULT)
    if not 0 <= args.first < args.trials:
        parser.error(f"--first must be in 0…{args.trials - 1} (--trials is {args.trials})")
    seed = secrets.randbits(32) if args.seed is None else args.seed
    out = args.out or default_out(seed, args.first)
    print(f"seed {seed}, trials {args.first}–{args.trials - 1}, {args.workers} worker(s) → {out}",
          flush=True)
    jobs = draw_trials(seed, args.trials)[args.first:]
    results: list[dict[str, Any]] = []
    with ProcessPoolExecutor(args.workers, initializer=os.nice, initargs=(10,)) as pool:
        for r in pool.map(trial, jobs):
            results.append(r)
            _write(out, seed, args.trials, results)  # a run cut short keeps the trials it finished
            print(f"  trial {r['trial']:2d}: south {r['south_m']:.3f} m across {r['across_m']:+.3f} m gust "
                  f"{r['gust_m_s']:.2f} m/s yaw {r['barrel_yaw_deg']:+5.1f}° → {r['stage']:7s} "
                  f"({r['attempts']} whips, rise {r.get('climb_rise_m')}, {r['cpu_s']} CPU-s)", flush=True)
    ok = sum(r["success"] for r in results)
    rate = ok / max(1, len(results))
    held = sum(r["grasp"] == "success" for r in results)
    stages = {stage: sum(r["stage"] == stage for r in results) for stage in STAGES}
    print(f"grasp held (the cables' verdict): {held}/{len(results)}; ended at {stages}")
    print(f"rate {ok}/{len(results)} = {100 * rate:.0f} % (seed {seed})")
    _write(out, seed, args.trials, results)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
