"""What holds an object in the array gripper through the hover and the release: contact per arm, and how
much of the object's weight the arms carry.

Why: array_pick.py loses most of its trees in the release (the object does not fall when the gripper
opens). This runs the benchmark's own trial (the same object, jitter and step as `array_pick.py --seed
S`, the first trial of the (arms, object) pair) through the mission engine and, every SAMPLE_S of the
mission's clock, takes every contact between the object and the arms from MuJoCo: per arm, the normal
force, the force's vertical part on the object (what the arm carries of its weight, `support_z_n`),
and which of the arm's units touch it (0 is the tip unit). It answers, at the end of the hover and
at the end of the release:

- `squeeze_ratio`: the arms' total normal force over the object's weight: about 1 when the object
  rests on the arms (hooked, carried from below), far above 1 when it is clamped between them;
- `support_z_n` against `weight_n`: the arms carry the object (support = weight) in the hover, and,
  if it was not released, still after the release;
- per arm, the units that touch: near the tip (curled in under the object) or near the base (the
  arm's root pressed on it).

Run:  .venv/bin/python benchmarks/array_release_probe.py --object tree16 [--arms 6] [--seed N]
Writes benchmarks/results/array_release_probe_<object>.json and prints the two snapshots.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("array_pick", ROOT / "benchmarks" / "array_pick.py")
assert _spec is not None and _spec.loader is not None
array_pick = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(array_pick)  # puts the project root on sys.path

from spirob_fleet.mission.local import LocalFleet  # noqa: E402
from spirob_fleet.provenance import write_result  # noqa: E402

SAMPLE_S = 0.1
GRIPPER = "array_gripper"
PHASES = ("approach", "descend", "curl", "lift", "check", "carry", "hover", "release")


def arm_contacts(world: Any, name: str) -> list[dict[str, Any]]:
    """Per arm: normal force (N), the vertical force on the object (N, + up) and the touching units."""
    model, data = world.model, world.data
    body = model.body(name).id
    obj = {g for g in range(model.ngeom) if int(model.geom_bodyid[g]) == body}
    owner = {g: (a, {int(b): i for i, b in enumerate(arm.body_ids)}) for a, arm in enumerate(world.arms)
             for g in arm.geom_ids}
    rows = [{"arm": a, "normal_n": 0.0, "support_z_n": 0.0, "units": set()} for a in range(len(world.arms))]
    wrench = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        g1, g2 = int(c.geom[0]), int(c.geom[1])
        if g1 in obj and g2 in owner:
            arm_geom, sign = g2, -1.0  # the frame's normal points from geom1 (the object) to geom2
        elif g2 in obj and g1 in owner:
            arm_geom, sign = g1, 1.0  # the force on geom2 (the object) is along the normal
        else:
            continue
        mujoco.mj_contactForce(model, data, i, wrench)
        force_world = np.asarray(c.frame).reshape(3, 3).T @ wrench[:3]  # on geom2, world frame
        a, units = owner[arm_geom]
        rows[a]["normal_n"] += abs(float(wrench[0])) / world.scale**2
        rows[a]["support_z_n"] += sign * float(force_world[2]) / world.scale**2
        rows[a]["units"].add(units[int(model.geom_bodyid[arm_geom])])
    for r in rows:
        r["normal_n"], r["support_z_n"] = round(r["normal_n"], 3), round(r["support_z_n"], 3)
        r["units"] = sorted(r["units"])
    return rows


class ProbingFleet(LocalFleet):
    """The local fleet, taking the object's contacts with every arm every SAMPLE_S."""

    def __init__(self, configs: list[Any], watch: str) -> None:
        super().__init__(configs)
        self.watch, self.samples, self.next_s = watch, [], 0.0

    def sleep(self, duration_s: float) -> None:
        super().sleep(duration_s)
        if self.now_s() < self.next_s:
            return
        self.next_s = self.now_s() + SAMPLE_S
        world = self.backends[GRIPPER].world
        name = next((k for k in world.object_names() if k.startswith(self.watch)), None)
        if name is None:
            return
        weight_n = float(world.model.body_subtreemass[world.model.body(name).id]) * 9.81 / world.scale**3
        arms = arm_contacts(world, name)
        self.samples.append({
            "t_s": round(self.now_s(), 3), "object_z_m": round(world.object_poses()[name][0][2], 4),
            "weight_n": round(weight_n, 4), "arms": arms,
            "normal_n": round(sum(a["normal_n"] for a in arms), 3),
            "support_z_n": round(sum(a["support_z_n"] for a in arms), 3)})


def snapshot(samples: list[dict[str, Any]], t_s: float) -> dict[str, Any]:
    """The sample nearest `t_s` before it, with the squeeze ratio."""
    s = max((x for x in samples if x["t_s"] <= t_s), key=lambda x: x["t_s"])
    return {**s, "squeeze_ratio": round(s["normal_n"] / s["weight_n"], 1) if s["weight_n"] else None}


def main() -> int:
    """Probe one pick, print the hover's and the release's snapshots, write the JSON."""
    args = array_pick.one_trial_args(__doc__.splitlines()[0], "tree16")
    rng = array_pick.pair_rng(args.seed, args.arms, args.object)
    configs = array_pick.fleet_configs(args.arms, array_pick.circle_radius_m(args.arms))
    with ProbingFleet(configs, args.object) as fleet:
        pick = array_pick.run_object(fleet, args.object, 1, rng, args.arms)
        samples = fleet.samples
    [row] = pick["picks"]
    phase_s = row["phase_s"] or {}
    print(f"{row['status']}: {row['message']}")
    if "release" not in phase_s or "hover" not in phase_s:
        print("no hover and release to probe: the object was lost before them")
        return 1
    release_end_s = samples[-1]["t_s"]  # the object is removed after the release: its last sample
    snaps = {"hover_end": snapshot(samples, release_end_s - phase_s["release"]),
             "release_end": snapshot(samples, release_end_s)}
    for when, s in snaps.items():
        print(f"{when}: object z {s['object_z_m']:.3f} m, weight {s['weight_n']:.3f} N, arms' normal force "
              f"{s['normal_n']:.2f} N (x{s['squeeze_ratio']} the weight), carried {s['support_z_n']:.3f} N")
        for a in s["arms"]:
            print(f"  arm {a['arm']}: {a['normal_n']:6.2f} N, up {a['support_z_n']:6.3f} N, "
                  f"units {a['units']}")
    out = {"benchmark": "array_release_probe", "object": args.object, "arms": args.arms, "seed": args.seed,
           "pick_step": array_pick.PICK, "pick": row, "snapshots": snaps, "sample_s": SAMPLE_S,
           "samples": samples}
    write_result(args.out or ROOT / "benchmarks" / "results" / f"array_release_probe_{args.object}.json", out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
