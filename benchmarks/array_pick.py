"""Array-gripper pick cycles: success rate per object and per number of arms (the paper's Figure 6C).

The paper picks ten objects of different shapes (Figure 6E, Table S2; five trials each) with arrays
of 3 to 8 SpiRobs and reaches more than 90 % with six. Here: the MuJoCo gripper
(devices/array_gripper.yaml, the sim's `arms` option set through DeviceConfig.model_copy) under
the simulated rigid arm, on LocalFleet (simulated time), through the mission engine's `array_pick`
step (spirob_fleet.mission.strategies.array) with the parameters of missions/array_pick_cycles.yaml.
Each trial places the object afresh at the pick spot with a seeded jitter (±JITTER_M in x and y, a
random turn about z), runs one pick cycle (approach, descend, curl, lift, hold check, release) and
removes it. Trees stand on their base disc.

The arms' circle grows with their number as in the paper ("a circle of larger diameter is needed to
distribute the arms"): radius = max(MIN_RADIUS_M, arms × ARM_PITCH_M / 2π), 40 mm for six. Each
object has its own grasp height (the mount's flange above the object's pose origin; a perception
source would give the object's height and width): 1 cm over a tall object's top (a tree's trunk, the
bottle), the arms curling along it; 8.5-9 cm over a short one's (a ball), the arms unrolling past it and
curling in under it; over a pot wider than the gripper, high enough that the open arms clear its rim
(OBJECTS says how each was found).

The pick is the strict one of the `array_pick` step: the object rises 90 % of the mount's lift,
stays in the gripper through a 0.3 m sideways carry and a 2 s hover, and drops when released; each
failure names the phase it was lost in (`lost_in`). Trials are drawn from `--seed` (a fresh one,
printed, unless given); every (arm count, object) pair gets its own generator from (seed, arms,
object), so a pair's trials do not depend on which other pairs run. Pairs run in a process pool of
`--workers` (at most 2: the machine has 2 cores).

Run:  .venv/bin/python benchmarks/array_pick.py [--arms 3 4 5 6 7 8] [--objects tree4 tennis_ball …]
                                               [--trials 5] [--seed N] [--workers 2] [--merge]
                                               [--solver newton] [--set FIELD=VALUE …]  (pick-step fields)
Writes benchmarks/results/array_pick.json (with --merge, updates the pairs it ran) and
benchmarks/results/array_pick.png (success rate against the number of arms, as the paper's Figure 6C,
with each object's rate), and prints the arms × object table. The machine is shared: wall times are
under load.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import secrets
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
# benchmarks/ holds a logging.py: keep this folder off sys.path so `import logging` finds the stdlib.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
sys.path.insert(0, str(ROOT))

from spirob_fleet.device_config import load_device_file  # noqa: E402
from spirob_fleet.mission.engine import MissionEngine  # noqa: E402
from spirob_fleet.mission.local import LocalFleet  # noqa: E402
from spirob_fleet.mission.spec import MissionSpec  # noqa: E402
from spirob_fleet.provenance import write_result  # noqa: E402
from spirob_fleet.sim.objects import parse_object, top_m  # noqa: E402

RESULT = ROOT / "benchmarks" / "results" / "array_pick.json"
MAX_WORKERS = 2
PICK_AT = (0.3, 0.0)
JITTER_M = 0.01
ARM_PITCH_M = 0.042
"""Arc length per arm on the mount's circle: the 30 mm base and a 12 mm gap."""
ARM_BASE_M = 0.030
"""The arms' base diameter (the paper's 30 mm): the circle's inside is its radius less half of it."""
MIN_RADIUS_M = 0.03

OPEN_DEPTH_M = 0.06
"""How far the open gripper's arms reach below the flange during the descent: 50-59 mm in traces of
the pot (seed 2018342793, 853d7d4), box and bottle (same seed, 563f876): array_pick_trace.py's lowest arm
point against the mount through the descent."""
CLEARANCE_M = 0.005
BRANCHED_CURL_TENSION_N = 30.0
"""The grasping pull for the trees (the other objects get PICK's 60 N): 30 N, the pull the trees had before
60 N was brought in for the objects without branches. 60 N did not pick the trees more often (27 of 40
tree picks, fresh seeds 961452258 and 911302495, against 13 of 20 at 30 N, 2016160726), both with the
flange over the trunk's top, not the tree's (see tree())."""
OVER_TOP_M = 0.01
"""A tall object narrower than the circle gets the flange this far over its top (its highest point)."""
POT_HEIGHT_M = 0.12


def over_top_grasp_height_m(obj: dict[str, Any]) -> float:
    """The flange OVER_TOP_M over the object's highest point (sim.objects.top_m), above its pose origin."""
    return round(top_m(parse_object(obj)) + OVER_TOP_M, 4)


def tree(branches: int) -> dict[str, Any]:
    """A tree of `branches` branches (TreeSpec's defaults), the flange OVER_TOP_M over its highest branch
    tip (sim.objects.top_m: 2.5-29 mm above the trunk's 0.21 m top, for 2-16 branches). Until 90a5d25 the
    flange went 1 cm over the trunk's top: the upper branches then stood among the arms' roots (the sim's
    flange does not collide; a real one would have stopped the descent), and the opening arms clamped
    them there: 18 of the 20 tree picks lost over three fresh seeds were lost in the release. A tree16 so
    held (dev seed 7) was pressed by the arms with 22 N in the hover and 57 N after the opening, its
    roots' units 22-25 touching (benchmarks/array_release_probe.py); over its top, 4 N, and released."""
    spec = {"kind": "tree", "branches": branches}
    return {**spec, "z": 0.0, "grasp_height_m": over_top_grasp_height_m(spec),
            "curl_tension_n": BRANCHED_CURL_TENSION_N}


OBJECTS: dict[str, dict[str, Any]] = {
    "tree8": tree(8),
    "tree4": tree(4),
    "tree2": tree(2),
    "tree16": tree(16),
    "tennis_ball": {"kind": "sphere", "diameter_m": 0.065, "mass_kg": 0.058, "z": 0.0325,
                    "grasp_height_m": 0.12},
    "pot": {"kind": "pot", "diameter_m": 0.16, "height_m": POT_HEIGHT_M, "mass_kg": 0.05, "z": 0.0,
            "grasp_height_m": round(POT_HEIGHT_M + OPEN_DEPTH_M + CLEARANCE_M, 3)},
    "plush": {"kind": "egg", "diameter_m": 0.07, "length_m": 0.09, "mass_kg": 0.04, "z": 0.045,
              "grasp_height_m": 0.13},
    "box": {"kind": "box", "size_m": [0.05, 0.05, 0.05], "z": 0.025, "grasp_height_m": 0.11},
    "bottle": {"kind": "cylinder", "diameter_m": 0.04, "height_m": 0.15, "z": 0.075, "grasp_height_m": 0.085,
               "wider_than_circle_grasp_height_m": 0.16},
    "small_ball": {"kind": "sphere", "diameter_m": 0.04, "z": 0.02, "grasp_height_m": 0.11},
}
"""Ten objects like the paper's Table S2: trees of 2/4/8/16 branches (the TreeSpec defaults: 20 cm
trunk, 7 cm branches at 45°, ~27 g), a tennis ball, a pot wider than the gripper, a plush toy (a soft
egg shape, 40 g), box, bottle, small ball. Their grasp heights follow what the curled arms can hold
(the curled bundle reaches ~9.5 cm below the flange; array_pick_trace.py):
- taller than that bundle and narrower than the arms' circle (its inner edge 25 mm from the axis with
  six arms): into the circle, the flange OVER_TOP_M (1 cm) over the top — its highest point, a tree's
  highest branch tip — the arms curling along the side: the trees (trunk 20 cm) and the bottle (150 mm;
  at 4.5 cm over its top the arms curled over its top and lost it);
- shorter: the flange 8.5-9 cm over the top, so the arms unroll down past it and curl in under it;
- wider than the open gripper (the pot): the open arms (OPEN_DEPTH_M below the flange) clear the rim by
  CLEARANCE_M. At 20 mm over the rim they were pressed onto it with 250-450 N through the descent and
  curl (array_pick_trace.py, seed 2018342793) and the pot rose 98-118 of 150 mm.
The pot's and the bottle's heights were changed after dev trials (seed 7: 3/3 each). With 3-5 arms (a
30-33 mm circle, its inside 15-18 mm from the axis) the bottle (20 mm radius) does not fit inside the
circle: there it is a short object like the box, the flange 8.5 cm over its top
(`wider_than_circle_grasp_height_m`; grasp_height_m() chooses) — set before any run with those arms."""

PICK = {
    "type": "array_pick", "gripper": "array_gripper", "mount": "rigid_arm",
    "approach_height_m": 0.45, "lift_height_m": 0.45,
    "curl_tension_n": 60.0, "release_tension_n": 20.0, "mount_speed_m_s": 0.25, "settle_s": 0.5,
    "curl_time_s": 4.0, "lift_speed_m_s": 0.05, "timeout_s": 40.0, "on_failure": "skip",
}
"""The pick step of missions/array_pick_cycles.yaml (grasp_height_m per object, from OBJECTS). The grasping
motor pulls with up to 60 N, the paper's figure for its 6-arm gripper (Figure 6E: "actuated by a maximum
force of 60 N"; the M2006's 1 N·m on its 12 mm spool would give 83 N); the trees' own is
BRANCHED_CURL_TENSION_N. At 30 N the box and the bottle were
held in none of 10 dev trials (seeds 1, 7 and 2018342793, at several heights); at 60 N and the heights
here, the box in 2 of 3 and the bottle in 3 of 3 (seed 7): the arms' squeeze on an object without an
undercut grows with the pull."""


def circle_radius_m(arms: int) -> float:
    """Radius of the arms' circle for `arms` arms (see the module's docstring)."""
    return max(MIN_RADIUS_M, arms * ARM_PITCH_M / (2 * math.pi))


def circle_inside_m(arms: int) -> float:
    """How far the inner edge of the arms' bases is from the mount's axis, with `arms` arms."""
    return circle_radius_m(arms) - ARM_BASE_M / 2


def grasp_height_m(spec: dict[str, Any], arms: int) -> float:
    """The object's grasp height with `arms` arms: its own, unless the object is wider than the circle's
    inside and has a height for that (`wider_than_circle_grasp_height_m`: the bottle)."""
    wide = spec.get("wider_than_circle_grasp_height_m")
    if wide is not None and spec["diameter_m"] / 2 > circle_inside_m(arms):
        return float(wide)
    return float(spec["grasp_height_m"])


def fleet_configs(arms: int, radius_m: float, solver: str = "scene") -> list[Any]:
    """The gripper with `arms` arms on a circle of `radius_m` (MuJoCo's `solver`: the scene's by default)
    and the rigid arm (its flange at the sim's arms-down orientation)."""
    gripper = load_device_file(ROOT / "devices" / "array_gripper.yaml")
    sim = {**gripper.backends.get("sim", {}), "arms": arms, "circle_radius_m": round(radius_m, 4),
           "solver": solver}
    gripper = gripper.model_copy(update={"backends": {**gripper.backends, "sim": sim}})
    arm = load_device_file(ROOT / "devices" / "rigid_arm.yaml")
    mount = {**arm.backends["mount_sim"], "home_quat_wxyz": [1.0, 0.0, 0.0, 0.0]}
    arm = arm.model_copy(update={"backends": {**arm.backends, "mount_sim": mount}})
    return [gripper, arm]


def fleet_with_arms(arms: int, radius_m: float, solver: str = "scene") -> LocalFleet:
    """A local fleet of fleet_configs(arms, radius_m, solver)."""
    return LocalFleet(fleet_configs(arms, radius_m, solver))


def trial_steps(name: str, trial: int, rng: np.random.Generator, arms: int = 6,
                overrides: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """Place the object (jittered), pick it (PICK, the object's own step fields for `arms` arms, then
    `overrides`: the run's --set), take it away."""
    spec = dict(OBJECTS[name])
    z = spec.pop("z")
    step = {"grasp_height_m": grasp_height_m(spec, arms)}
    if "curl_tension_n" in spec:
        step["curl_tension_n"] = spec.pop("curl_tension_n")
    spec.pop("grasp_height_m")
    spec.pop("wider_than_circle_grasp_height_m", None)
    dx, dy = rng.uniform(-JITTER_M, JITTER_M, 2)
    yaw = rng.uniform(0, 2 * math.pi)
    x, y = PICK_AT[0] + dx, PICK_AT[1] + dy
    obj = f"{name}_{trial}"
    add = [{**spec, "name": obj, "position_m": [x, y, z],
                "quat_wxyz": [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]}]
    return [
        {"type": "scene", "device": "array_gripper", "add": add},
        {**PICK, "name": f"pick {obj}", "object": obj, **step, **(overrides or {})},
        {"type": "scene", "device": "array_gripper", "remove": [a["name"] for a in add]},
    ]


def run_object(fleet: LocalFleet, name: str, trials: int, rng: np.random.Generator, arms: int = 6,
               overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """`trials` pick cycles of one object in one mission (the fleet's gripper has `arms` arms); per-trial
    outcome and measured values."""
    steps: list[dict[str, Any]] = [{"type": "activate", "devices": ["array_gripper", "rigid_arm"]}]
    for k in range(trials):
        steps += trial_steps(name, k, rng, arms, overrides)
    spec = MissionSpec.model_validate({"name": "array_pick_bench", "steps": steps})
    started, cpu_started = time.perf_counter(), time.process_time()
    sim_started = fleet.now_s()
    result = MissionEngine(spec, fleet).run()
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu_started
    picks = result.records("array_pick")
    rows = []
    for rec in picks:
        m = rec.measured
        rows.append({"held": rec.status == "success", "lost_in": m.get("lost_in", "error"),
                     "status": rec.status, "message": rec.message, "max_drift_m": m.get("max_drift_m"),
                     "object_lift_m": m.get("object_lift_m"), "mount_lift_m": m.get("mount_lift_m"),
                     "object_drop_m": m.get("object_drop_m"), "hold_tension_n": m.get("hold_tension_n"),
                     "curl_tension_n": m.get("curl_tension_n"), "contact_force_n": m.get("contact_force_n"),
                     "phase_s": m.get("phase_s")})
    ok = sum(r["held"] for r in rows)
    lost: dict[str, int] = {}
    for r in rows:
        if not r["held"]:
            lost[str(r["lost_in"])] = lost.get(str(r["lost_in"]), 0) + 1
    return {"trials": len(rows), "successes": ok, "success_rate": ok / max(1, len(rows)), "lost_in": lost,
            "mission_outcome": result.outcome, "wall_s": round(wall, 1), "cpu_s": round(cpu, 1),
            "sim_s": round(fleet.now_s() - sim_started, 2), "picks": rows}


def pair_rng(seed: int, arms: int, name: str) -> np.random.Generator:
    """The generator of an (arm count, object) pair's trials; its first trial is what the one-trial tools
    (array_pick_trace.py, array_release_probe.py) replay."""
    return np.random.default_rng([seed, arms, list(OBJECTS).index(name)])


def one_trial_args(description: str, default_object: str) -> argparse.Namespace:
    """The command line of a tool that replays the first trial of one (arms, object) pair: --object,
    --arms (1 to 12), --seed (a fresh one, printed, unless given), --out."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--object", default=default_object, choices=list(OBJECTS))
    ap.add_argument("--arms", type=int, default=6)
    ap.add_argument("--seed", type=int, default=None,
                    help="array_pick.py's trial seed (default: a fresh one, printed)")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    if not 1 <= args.arms <= 12:
        ap.error("--arms must be 1 to 12")
    if args.seed is None:
        args.seed = secrets.randbelow(2**31)
    print(f"seed {args.seed} (rerun with --seed {args.seed})", flush=True)
    return args


def run_pair(arms: int, name: str, trials: int, seed: int, radius_m: float, solver: str,
             overrides: dict[str, Any]) -> tuple[int, str, dict[str, Any]]:
    """One (arm count, object) pair on a fresh gripper, its trials drawn from (seed, arms, object); the
    run's --set `overrides` win over PICK and the object's own fields."""
    rng = pair_rng(seed, arms, name)
    with fleet_with_arms(arms, radius_m, solver) as fleet:
        return arms, name, run_object(fleet, name, trials, rng, arms, overrides)


def main() -> int:
    """Run the benchmark, print the table, write the JSON and the PNG."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", type=int, nargs="+", default=[6])
    ap.add_argument("--objects", nargs="+", default=list(OBJECTS), choices=list(OBJECTS))
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--circle-radius", type=float, default=None,
                    help="radius of the arms' circle (m) for every arm count, instead of the default rule")
    ap.add_argument("--set", nargs="+", default=[], metavar="FIELD=VALUE",
                    help="override fields of the pick step, e.g. curl_pull_m=0.15 hold_grasp=tension")
    ap.add_argument("--solver", choices=["scene", "newton", "pgs"], default="scene",
                    help="the gripper's MuJoCo solver (scene: its default, PGS)")
    ap.add_argument("--seed", type=int, default=None, help="trial seed (default: a fresh one, printed)")
    ap.add_argument("--workers", type=int, default=MAX_WORKERS, help=f"processes (1 to {MAX_WORKERS})")
    ap.add_argument(
        "--merge", action="store_true", help="update the pairs run in an existing result file",
    )
    ap.add_argument("--out", type=Path, default=RESULT)
    args = ap.parse_args()
    check_run_args(ap, args)
    try:
        overrides = step_overrides(args.set)
        PICK.update(overrides)  # as run, in the result file (a worker process keeps the module's PICK)
        probe_step = {**PICK, "object": "o", "grasp_height_m": 0.1}
        MissionSpec.model_validate({"name": "check", "steps": [probe_step]})
    except ValueError as exc:  # pydantic's ValidationError is a ValueError: names the bad field
        ap.error(str(exc))
    if args.seed is None:
        args.seed = secrets.randbelow(2**31)
    print(f"seed {args.seed} (rerun with --seed {args.seed})", flush=True)

    table: dict[str, dict[str, Any]] = {}
    jobs = []
    for arms in args.arms:
        radius_m = circle_radius_m(arms) if args.circle_radius is None else args.circle_radius
        table[str(arms)] = {"objects": {}, "circle_radius_m": round(radius_m, 4)}
        jobs += [(arms, name, args.trials, args.seed, radius_m, args.solver, overrides)
                 for name in args.objects]
    out: dict[str, Any] = {}
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futures = [pool.submit(run_pair, *job) for job in jobs]
        for k, future in enumerate(futures):
            arms, name, r = future.result()
            table[str(arms)]["objects"][name] = r
            print(f"arms {arms} {name:12s} {r['successes']}/{r['trials']}  lost in {r['lost_in']}  "
                  f"({r['wall_s']:.0f} s wall for {r['sim_s']:.0f} s simulated)", flush=True)
            out = write(args, table, complete=k == len(futures) - 1)
    print_table(out["by_arms"])
    plot(out, args.out.with_suffix(".png"))
    print(f"wrote {args.out}")
    return 0


def check_run_args(ap: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """--workers within the pool's bound and at least one trial, or the parser's error."""
    if not 1 <= args.workers <= MAX_WORKERS:
        ap.error(f"--workers must be 1 to {MAX_WORKERS} (the machine has 2 cores)")
    if args.trials < 1:
        ap.error("--trials must be at least 1")


def step_overrides(pairs: list[str]) -> dict[str, Any]:
    """`FIELD=VALUE` pairs as step fields (numbers as floats); the mission spec validates them."""
    out: dict[str, Any] = {}
    for pair in pairs:
        field, sep, value = pair.partition("=")
        if not sep or not field:
            raise ValueError(f"--set wants FIELD=VALUE, got {pair!r}")
        try:
            out[field] = float(value)
        except ValueError:
            out[field] = value
    return out


def write(args: argparse.Namespace, table: dict[str, Any], complete: bool) -> dict[str, Any]:
    """Write the result file after every object (a run cut short keeps what it measured); with --merge,
    the arm counts already in the file (e.g. from a run in parallel) are kept unless run here."""
    old = json.loads(args.out.read_text()).get("by_arms", {}) if args.merge and args.out.exists() else {}
    merged = dict(old)
    for arms, row in table.items():  # objects of an arm count run here replace theirs, others stay
        if not row["objects"]:
            continue
        objects = {**old.get(arms, {}).get("objects", {}), **row["objects"]}
        n = sum(r["trials"] for r in objects.values())
        ok = sum(r["successes"] for r in objects.values())
        merged[arms] = {**row, "objects": objects, "trials": n, "success_rate": ok / max(1, n),
                        "seed": args.seed}  # with --merge, rows from other runs keep their own
    out = {
        "benchmark": "array_pick",
        "what": "array gripper pick cycles in MuJoCo through the mission engine (array_pick step)",
        "pick_step": PICK,
        "solver": args.solver,
        "objects": OBJECTS,
        "jitter_m": JITTER_M,
        "seed": args.seed,
        "seeds_note": "trials of a pair drawn from numpy default_rng([seed, arms, object index])",
        "complete_this_run": complete,
        "machine": {"python": platform.python_version(), "cpus": 2,
                    "note": "shared with other work (under load)"},
        "by_arms": dict(sorted(merged.items(), key=lambda kv: int(kv[0]))),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_result(args.out, out)
    return out


def print_table(by_arms: dict[str, Any]) -> None:
    """Success rate per arms × object (successes/trials) and per arm count."""
    names = sorted({o for row in by_arms.values() for o in row["objects"]}, key=list(OBJECTS).index)
    print("arms  " + " ".join(f"{n:>11s}" for n in names) + "      all")
    for arms, row in by_arms.items():
        cells = []
        for n in names:
            r = row["objects"].get(n)
            cells.append(f"{r['successes']}/{r['trials']:<2d}".rjust(11) if r else " " * 11)
        print(f"{arms:>4s}  " + " ".join(cells) + f"  {100 * row['success_rate']:5.1f} %")


def pyplot() -> Any:
    """matplotlib's pyplot on the Agg backend, or None (said) without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("no matplotlib: PNG not written (./scripts/bootstrap installs it)")
        return None
    return plt


def plot(out: dict[str, Any], path: Path) -> None:
    """Success rate against the number of arms (bars, all objects) and each object's rate (dots)."""
    plt = pyplot()
    if plt is None:
        return
    by_arms = out["by_arms"]
    arms = [int(a) for a in by_arms]
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    ax.bar(arms, [100 * by_arms[str(a)]["success_rate"] for a in arms], color="#4a8bd0", width=0.6,
           label="all objects")
    for a in arms:
        for i, (_name, r) in enumerate(sorted(by_arms[str(a)]["objects"].items())):
            ax.plot(a - 0.25 + 0.5 * i / max(1, len(by_arms[str(a)]["objects"]) - 1), 100 * r["success_rate"],
                    "o", ms=3, color="k", alpha=0.5)
        n = by_arms[str(a)]["trials"]
        ax.text(a, 2, f"n={n}", ha="center", fontsize=7, color="white")
    ax.axhline(90, ls="--", color="grey", lw=0.8)
    ax.set_xlabel("number of arms")
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 105)
    ax.set_xticks(arms)
    seeds = sorted({str(row.get("seed", out["seed"])) for row in by_arms.values()})
    ax.set_title(f"array pick, strict (seed {', '.join(seeds)}); dots: per object", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    print(f"wrote {path}")


if __name__ == "__main__":
    sys.exit(main())
