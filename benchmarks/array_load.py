"""Load capacity of the 6-arm array gripper: the force that pulls a tree out of its grasp (Figure 6D).

The paper measures, with a force sensor, the force needed to pull five tree-shaped objects (2, 4, 8,
8 and 16 branches) out of the 6-arm gripper's grasp, and finds it grows with the branches up to 8 and
is lower at 16 ("not enough space for the gripper to fully entangle"). Here, per trial: a tree (the
TreeSpec defaults: 20 cm trunk, 7 cm branches at 45°; the second 8-branch tree, whose shape the text
does not give, has 9 cm branches at 25°, our choice) stands jittered (±JITTER_M, a random turn) at the
pick spot; the gripper runs the pick cycle's motions (benchmarks/array_hold_probe.py,
open_descend_curl: open, descend to 1 cm over the tree's highest point as array_pick's trees, curl
with the grasping cable capped at the pick's tension for trees, 30 N, then held at it), lifts LIFT_M,
and then a downward force on the tree's centre of mass, like the sensor's pull, grows at PULL_RATE_N_S
until the tree has left its place in the gripper by PULLED_OUT_M: the force then (the tree's weight not
included) is the trial's load capacity. A tree that does not come up with the lift has capacity 0.

Also measured, once per trial while the tree hangs in the grasp: the cost of the model (wall time per
simulated second through the sim backend) against bare MuJoCo (mj_step on a copy of the same model and
state, no motor loop, no Python per tick): the simulation-speed issue's ratio.

Run:  .venv/bin/python benchmarks/array_load.py [--trees tree2 tree4 tree8 tree8b tree16] [--trials 3]
                                               [--seed N] [--workers 2]
Writes benchmarks/results/array_load.json and array_load.png (capacity per tree, as Figure 6D).
"""

from __future__ import annotations

import argparse
import copy
import math
import runpy
import secrets
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parents[1]


hold_probe = SimpleNamespace(**runpy.run_path(str(ROOT / "benchmarks" / "array_hold_probe.py")))
"""The hold probe's functions (it loads the pick benchmark and puts the project root on sys.path)."""
scoop_probe, array_pick = hold_probe.scoop_probe, hold_probe.array_pick

from spirob_fleet.provenance import write_result  # noqa: E402
from spirob_fleet.sim.objects import parse_object, top_m  # noqa: E402

RESULT = ROOT / "benchmarks" / "results" / "array_load.json"
MAX_WORKERS = array_pick.MAX_WORKERS
TREES: dict[str, dict[str, Any]] = {
    "tree2": {"kind": "tree", "branches": 2},
    "tree4": {"kind": "tree", "branches": 4},
    "tree8": {"kind": "tree", "branches": 8},
    "tree8b": {"kind": "tree", "branches": 8, "branch_length_m": 0.09, "branch_elevation_deg": 25.0},
    "tree16": {"kind": "tree", "branches": 16},
}
TOP_M = {name: top_m(parse_object(tree)) for name, tree in TREES.items()}
"""Each tree's highest point above its base (its highest branch tip)."""
GRASP_HEIGHT_M = {name: array_pick.over_top_grasp_height_m(tree) for name, tree in TREES.items()}
"""The mount's flange above the tree's base at the curl: as benchmarks/array_pick.py's trees, OVER_TOP_M
over the tree's own top."""
CURL_TENSION_N = array_pick.OBJECTS["tree8"]["curl_tension_n"]
LIFT_M, LIFT_SPEED_M_S = 0.05, 0.05
PULL_RATE_N_S = 4.0
"""How fast the pull grows: slow against the arms' settling (tens of ms), like a hand-cranked sensor."""
MAX_PULL_N = 30.0
PULLED_OUT_M = 0.02
"""Out of the grasp: the tree is this far below where it sat in the gripper."""
COST_S = 0.3


def cost_ratio(group: Any, p: Any) -> dict[str, float]:
    """Wall time per simulated second of the backend (COST_S of hold) and of bare mj_step on a copy."""
    model = group.world.model
    data = copy.copy(group.world.data)
    started = time.perf_counter()
    p.run(COST_S)
    backend_s = (time.perf_counter() - started) / COST_S
    steps = round(COST_S / model.opt.timestep)
    started = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    bare_s = (time.perf_counter() - started) / COST_S
    return {"backend_wall_per_sim_s": round(backend_s, 3), "bare_mujoco_wall_per_sim_s": round(bare_s, 3),
            "ratio": round(backend_s / bare_s, 3)}


def trial(name: str, rng: np.random.Generator) -> dict[str, Any]:
    """One jittered grasp, lift and pull-out of a fresh tree."""
    dx, dy = rng.uniform(-scoop_probe.JITTER_M, scoop_probe.JITTER_M, 2)
    yaw = rng.uniform(0, 2 * math.pi)
    x, y = scoop_probe.PICK_AT[0] + dx, scoop_probe.PICK_AT[1] + dy
    group = scoop_probe.gripper()
    try:
        group.add_object({**TREES[name], "name": "obj", "position_m": [x, y, 0.0],
                          "quat_wxyz": [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]})
        p, at_cap = hold_probe.open_descend_curl(group, (x, y), TOP_M[name], GRASP_HEIGHT_M[name],
                                                   CURL_TENSION_N)
        p.run(0.5)
        world = group.world
        body = world.model.body("obj").id
        mass_kg = float(world.model.body_subtreemass[body])
        before_z, mount0 = group.object_poses()["obj"][0][2], p.mount[2]
        p.run(LIFT_M / LIFT_SPEED_M_S + 0.5, mount0 + LIFT_M, LIFT_SPEED_M_S)
        rise = group.object_poses()["obj"][0][2] - before_z
        cost = cost_ratio(group, p)
        row: dict[str, Any] = {"lift_rise_m": round(rise, 4), "mass_kg": round(mass_kg, 4),
                               "solver_at_cap_fraction": at_cap, "cost": cost}
        if rise < 0.9 * LIFT_M:
            return {**row, "held": False, "pull_out_n": 0.0}
        sat_z = group.object_poses()["obj"][0][2]
        force_n = 0.0
        while force_n < MAX_PULL_N:
            force_n += PULL_RATE_N_S * scoop_probe.TICK_S
            world.data.xfrc_applied[body, 2] = -force_n
            p.tick()
            if sat_z - group.object_poses()["obj"][0][2] > PULLED_OUT_M:
                break
        world.data.xfrc_applied[body, :] = 0.0
        return {**row, "held": True, "pull_out_n": round(force_n, 3),
                "capped": force_n >= MAX_PULL_N}
    finally:
        group.close()


def run_tree(name: str, trials: int, seed: int) -> tuple[str, dict[str, Any]]:
    """The trials of one tree, drawn from (seed, tree index)."""
    rng = np.random.default_rng([seed, list(TREES).index(name)])
    started = time.perf_counter()
    rows = [trial(name, rng) for _ in range(trials)]
    forces = [r["pull_out_n"] for r in rows]
    return name, {"trials": rows, "pull_out_n_mean": round(float(np.mean(forces)), 3),
                  "pull_out_n_std": round(float(np.std(forces)), 3), "held": sum(r["held"] for r in rows),
                  "wall_s": round(time.perf_counter() - started, 1)}


def plot(out: dict[str, Any], path: Path) -> None:
    """Pull-out force per tree (mean and each trial), as Figure 6D."""
    plt = array_pick.pyplot()
    if plt is None:
        return
    names = list(out["by_tree"])
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    means = [out["by_tree"][n]["pull_out_n_mean"] for n in names]
    ax.bar(range(len(names)), means, color="#4a8bd0", width=0.6)
    for i, n in enumerate(names):
        for t in out["by_tree"][n]["trials"]:
            ax.plot(i, t["pull_out_n"], "o", ms=3, color="k", alpha=0.6)
    ax.set_xticks(range(len(names)), [f"{n}\n({TREES[n]['branches']} br.)" for n in names], fontsize=8)
    ax.set_ylabel("pull-out force (N)")
    ax.set_title(f"6-arm load capacity (seed {out['seed']}, {out['trials']} trials each)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    print(f"wrote {path}")


def main() -> int:
    """Run the trials, print them, write the JSON and the PNG."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trees", nargs="+", default=list(TREES), choices=list(TREES))
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--seed", type=int, default=None, help="trial seed (default: a fresh one, printed)")
    ap.add_argument("--workers", type=int, default=MAX_WORKERS, help=f"processes (1 to {MAX_WORKERS})")
    ap.add_argument("--out", type=Path, default=RESULT)
    args = ap.parse_args()
    array_pick.check_run_args(ap, args)
    if args.seed is None:
        args.seed = secrets.randbelow(2**31)
    print(f"seed {args.seed} (rerun with --seed {args.seed})", flush=True)
    by_tree: dict[str, Any] = {}
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        for name, r in pool.map(run_tree, args.trees, [args.trials] * len(args.trees),
                                [args.seed] * len(args.trees)):
            by_tree[name] = r
            costs = [t["cost"]["ratio"] for t in r["trials"]]
            print(f"{name:7s} pull-out {[t['pull_out_n'] for t in r['trials']]} N (mean "
                  f"{r['pull_out_n_mean']:.2f}), held {r['held']}/{len(r['trials'])}, cost vs bare MuJoCo "
                  f"{costs}x, {r['wall_s']:.0f} s wall", flush=True)
    out = {"benchmark": "array_load", "what": "force pulling a tree out of the 6-arm grasp (Figure 6D)",
           "trees": TREES, "grasp_height_m": GRASP_HEIGHT_M, "curl_tension_n": CURL_TENSION_N,
           "lift_m": LIFT_M, "pull_rate_n_s": PULL_RATE_N_S, "max_pull_n": MAX_PULL_N,
           "pulled_out_m": PULLED_OUT_M, "jitter_m": scoop_probe.JITTER_M, "seed": args.seed,
           "seeds_note": "trials of a tree drawn from numpy default_rng([seed, tree index])",
           "trials": args.trials, "by_tree": by_tree,
           "machine": {"cpus": 2, "note": "shared with other work (under load)"}}
    write_result(args.out, out)
    plot(out, args.out.with_suffix(".png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
