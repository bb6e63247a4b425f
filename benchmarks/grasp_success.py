"""Grasp success of the octopus strategy in simulation: the paper's protocol (six objects × six positions).

Each trial is a fresh simulated planar arm (devices/planar_arm.yaml, MuJoCo) on LocalFleet running
a mission through the mission engine: the object placed in the scene, `activate`, `octopus_grasp`
(target: the object, so its position comes from the scene, as a camera would give it). The contact
threshold comes from one `calibrate_contact` mission run first (stored in a temporary calibration
store), as the paper set it from no-contact runs. A trial succeeds when the step succeeds (decided
from the cables) AND the scene says the object is held (`grasp_held`: the arm touches it through
the hold check and it was not dropped). Objects are held in place (fixed), as the paper's were
handed by a person to the 2-cable robot; `--free` leaves them free on the table (pushed away by a
light touch: the harder case the paper's discussion mentions).

    .venv/bin/python benchmarks/grasp_success.py                 # the default 6 × 6 protocol
    .venv/bin/python benchmarks/grasp_success.py --objects cylinder:0.03 box:0.06 --positions 0.3,20
    .venv/bin/python benchmarks/grasp_success.py --fit --objects cylinder:0.05 --f1 4 7 10 13 16 \
        --positions 0.24,10 0.24,20 … --save-calibration calibration   # sweep F1⁰ → fit c0..c2

The fit (the paper "determined experimentally" its c0..c2): for each position, grasp with
F1⁰ = 4…16 N (c1 = c2 = 0, c0 = F1⁰); the middle of the F1⁰ range that grasped is that position's
F1⁰; least squares of F1⁰ = −c1·p + c2·α + c0 through them. --save-calibration puts c0..c2 in the
device's calibration store, where octopus_grasp takes them (before the built-in fit).

Prints the object × position table and the rate; writes benchmarks/results/grasp_success.json.
"""

from __future__ import annotations

import sys
from pathlib import Path

# benchmarks/logging.py (another benchmark) would shadow the standard library's `logging` module
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from typing import Any  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DEVICE_FILE = ROOT / "devices" / "planar_arm.yaml"
RESULT = ROOT / "benchmarks" / "results" / "grasp_success.json"
DEVICE = "planar_arm"
OBJECT_Z_M = 0.0

DEFAULT_OBJECTS = ["cylinder:0.025", "cylinder:0.05", "cylinder:0.1", "sphere:0.06", "box:0.05", "egg:0.045"]
"""The paper's 25/50/100 mm cylinders (Figure 3C) and a ball, a box and an egg (Figure 3E)."""
DEFAULT_POSITIONS = ["0.24,22", "0.28,18", "0.28,25", "0.32,15", "0.32,20", "0.34,15"]
"""(p m, α deg) spread over the graspable area of the simulated arm (mapped with --fit and a 50 mm
cylinder: p 0.24–0.36 m, α 10–30°), where the 100 mm cylinder clears the arm at rest."""


def object_spec(text: str, fixed: bool) -> dict[str, Any]:
    """'kind:size_m' → a scene object resting on the table (its centre at the arm's mid-height)."""
    kind, _, size = text.partition(":")
    size_m = float(size) if size else 0.05
    if kind == "cylinder":
        spec = {"kind": "cylinder", "diameter_m": size_m, "height_m": 0.1, "z": 0.05}
    elif kind == "sphere":
        spec = {"kind": "sphere", "diameter_m": size_m, "z": size_m / 2}
    elif kind == "box":
        spec = {"kind": "box", "size_m": [size_m, size_m, 0.1], "z": 0.05}
    elif kind == "egg":
        spec = {
            "kind": "egg",
            "diameter_m": size_m,
            "length_m": size_m * 1.3,
            "quat_wxyz": [math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0],
            "z": size_m / 2,
        }
    else:
        raise SystemExit(f"unknown object kind {kind!r}: use cylinder, sphere, box or egg")
    spec["fixed"] = fixed
    return spec


def parse_position(text: str) -> tuple[float, float]:
    """'p_m,alpha_deg' → (p m, α rad)."""
    p, _, a = text.partition(",")
    return float(p), math.radians(float(a or 0.0))


def calibrate(store_dir: str, margin: float | None = None) -> dict[str, Any]:
    """Run the calibrate_contact mission once (nothing in the scene); return the stored calibration."""
    from spirob_fleet.mission.calibration import CalibrationStore
    from spirob_fleet.mission.engine import MissionEngine
    from spirob_fleet.mission.local import LocalFleet
    from spirob_fleet.mission.spec import load_mission

    store = CalibrationStore(store_dir)
    spec = load_mission(ROOT / "missions" / "calibrate_contact.yaml")
    if margin is not None:
        steps = [
            s.model_copy(update={"margin": margin}) if s.type == "calibrate_contact" else s
            for s in spec.steps
        ]
        spec = spec.model_copy(update={"steps": steps})
    with LocalFleet.from_files([DEVICE_FILE]) as fleet:
        result = MissionEngine(spec, fleet, calibration=store.get).run()
    if result.outcome != "success":
        raise SystemExit(f"calibration failed: {result.reason}")
    return store.get(DEVICE)


def trial(job: dict[str, Any]) -> dict[str, Any]:
    """One grasp: a fresh simulated arm, the object at (p, α), the octopus_grasp mission."""
    from spirob_fleet.mission.calibration import CalibrationStore
    from spirob_fleet.mission.engine import MissionEngine
    from spirob_fleet.mission.local import LocalFleet
    from spirob_fleet.mission.spec import MissionSpec

    p, alpha = job["p_m"], job["alpha_rad"]
    obj = dict(job["object"])
    z = obj.pop("z")
    obj.update(name="target", position_m=[p * math.cos(alpha), p * math.sin(alpha), z])
    step: dict[str, Any] = {
        "type": "octopus_grasp",
        "device": DEVICE,
        "target": {"object": "target"},
        "timeout_s": 40,
    }
    step.update(job.get("step", {}))
    spec = MissionSpec.model_validate(
        {
            "name": "grasp_trial",
            "scene": {DEVICE: [obj]},
            "steps": [{"type": "activate", "devices": [DEVICE]}, step],
        }
    )
    store = CalibrationStore(job["store"])
    t0 = time.perf_counter()
    try:
        with LocalFleet.from_files([DEVICE_FILE]) as fleet:
            result = MissionEngine(spec, fleet, calibration=store.get).run()
    except Exception as exc:  # a trial that cannot start is a failed trial, with its reason
        return {**_key(job), "success": False, "reason": f"{type(exc).__name__}: {exc}", "wall_s": 0.0}
    rec = result.records("octopus_grasp")[0]
    m = rec.measured
    ok = rec.status == "success" and bool(m.get("grasp_held"))
    reason = rec.message if rec.status == "success" else f"{rec.status}: {rec.message}"
    if rec.status == "success" and not m.get("grasp_held"):
        reason = f"cables said grasped, scene says not held (contact {m.get('hold_contact_fraction')})"
    keep = (
        "f1_n",
        "contact_current_a",
        "contact_threshold_a",
        "contact_time_s",
        "scene_first_touch_s",
        "contact_reach_length_m",
        "grasp_held",
        "hold_contact_force_n",
        "object_towards_base_m",
        "peak_tension_n",
        "final_phase",
    )
    return {
        **_key(job),
        "success": ok,
        "step_status": rec.status,
        "reason": reason,
        "measured": {k: m.get(k) for k in keep},
        "wall_s": time.perf_counter() - t0,
    }


def _key(job: dict[str, Any]) -> dict[str, Any]:
    return {
        "object": job["name"],
        "p_m": job["p_m"],
        "alpha_deg": round(math.degrees(job["alpha_rad"]), 1),
        "f1_override_n": job.get("step", {}).get("c0"),
    }


def run_jobs(jobs: list[dict[str, Any]], workers: int) -> list[dict[str, Any]]:
    """Run trials on `workers` processes, printing progress."""
    out = []
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for i, res in enumerate(pool.map(trial, jobs), 1):
            mark = "ok " if res["success"] else "FAIL"
            print(
                f"  [{i}/{len(jobs)}] {mark} {res['object']:>14} p={res['p_m']:.2f} "
                f"α={res['alpha_deg']:5.1f}° "
                f"{res['reason'][:90]}",
                flush=True,
            )
            out.append(res)
    return out


def table(results: list[dict[str, Any]], positions: list[str]) -> str:
    """The object × position table (✓ / ✗) and the per-object rate."""
    names = list(dict.fromkeys(r["object"] for r in results))
    head = f"{'object':>16} | " + " | ".join(f"{p:>8}" for p in positions) + " | rate"
    lines = [head, "-" * len(head)]
    for name in names:
        row = [r for r in results if r["object"] == name]
        cells = " | ".join(f"{'✓' if r['success'] else '✗':>8}" for r in row)
        lines.append(f"{name:>16} | {cells} | {sum(r['success'] for r in row)}/{len(row)}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the protocol (or the F1⁰ sweep with --fit), print the table, write the result file."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--objects", nargs="+", default=DEFAULT_OBJECTS, help="kind:size_m (cylinder, sphere, box, egg)"
    )
    ap.add_argument("--positions", nargs="+", default=DEFAULT_POSITIONS, help="p_m,alpha_deg")
    ap.add_argument(
        "--free",
        action="store_true",
        help="objects rest free on the table (default: held in place, as the paper's were handed "
        "by a person)",
    )
    ap.add_argument("--jobs", type=int, default=2, help="parallel trials (the machine has 2 cores)")
    ap.add_argument("--fit", action="store_true", help="sweep F1⁰ at each position and fit c0..c2")
    ap.add_argument("--f1", nargs="+", type=float, default=[6, 8, 10, 12, 14, 16], help="F1⁰ values of --fit")
    ap.add_argument("--margin", type=float, help="calibration margin (default: the mission file's)")
    ap.add_argument("--out", type=Path, default=RESULT)
    ap.add_argument("--fit-out", type=Path, help="with --fit: write the sweep there")
    ap.add_argument(
        "--save-calibration",
        type=Path,
        metavar="DIR",
        help="with --fit: store the fitted c0..c2 in the device's calibration in DIR (e.g. calibration)",
    )
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="grasp_cal_") as store:
        cal = calibrate(store, args.margin)
        print(
            f"calibrated: threshold {cal['contact_current_a']:.3f} A at F1⁰ = "
            f"{cal['contact_reference_f1_n']:.1f} N, "
            f"slope {cal['contact_current_slope_a_per_n'] * 1000:.1f} mA/N, "
            f"per-pull profile of {len(cal['contact_profile_f1_n'])} runs, empty grasp at "
            f"{cal['empty_grasp_length_m'] * 100:.1f} cm"
        )
        positions = [parse_position(p) for p in args.positions]
        objects = [(name, object_spec(name, not args.free)) for name in args.objects]
        base = {"store": store}
        if args.fit:
            return fit(args, objects, positions, base, cal, t0)
        jobs = [
            {**base, "name": n, "object": o, "p_m": p, "alpha_rad": a}
            for n, o in objects
            for p, a in positions
        ]
        print(
            f"{len(jobs)} trials ({len(objects)} objects × {len(positions)} positions), {args.jobs} workers"
        )
        results = run_jobs(jobs, args.jobs)
    wall = time.perf_counter() - t0
    rate = sum(r["success"] for r in results) / len(results)
    print(table(results, args.positions))
    print(
        f"success rate {rate:.1%} ({sum(r['success'] for r in results)}/{len(results)}; "
        "goal ≥ 90 %, paper 94.4 %)"
        f"; {wall:.0f} s wall on a loaded 2-core machine"
    )
    summary = {
        "benchmark": "grasp_success",
        "rate": rate,
        "trials": len(results),
        "successes": sum(r["success"] for r in results),
        "goal": 0.9,
        "paper_rate": 0.944,
        "objects": args.objects,
        "positions": args.positions,
        "fixed_objects": not args.free,
        "calibration": cal,
        "wall_s": wall,
        "results": results,
        "note": "simulated time on LocalFleet; wall time measured under load from other work",
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(summary, indent=2, default=str) + "\n")
    print(f"wrote {args.out}")
    return 0


def fit(args, objects, positions, base, cal, t0) -> int:
    """F1⁰ sweep: for each object and position, which F1⁰ (c1 = c2 = 0, c0 = F1⁰) grasps; fit c0..c2."""
    from spirob_fleet.mission.strategies.octopus_rule import fit_coefficients, fit_coefficients_to_sweep

    jobs = [
        {**base, "name": n, "object": o, "p_m": p, "alpha_rad": a, "step": {"c0": f1, "c1": 0.0, "c2": 0.0}}
        for n, o in objects
        for p, a in positions
        for f1 in args.f1
    ]
    print(f"F1⁰ sweep: {len(jobs)} trials")
    results = run_jobs(jobs, args.jobs)
    samples, rows = [], []
    for name, _ in objects:
        for p, a in positions:
            good = [
                r["f1_override_n"]
                for r in results
                if r["object"] == name
                and r["p_m"] == p
                and r["alpha_deg"] == round(math.degrees(a), 1)
                and r["success"]
            ]
            rows.append({"object": name, "p_m": p, "alpha_deg": math.degrees(a), "successful_f1_n": good})
            print(f"{name:>14} p={p:.2f} α={math.degrees(a):5.1f}°: grasps with F1⁰ = {good}")
            if good:
                samples.append((p, a, (min(good) + max(good)) / 2))
    coeffs = fit_coefficients(samples) if len(samples) >= 3 else None
    print(f"fit (least squares through the middles): c0, c1, c2 = {coeffs}" if coeffs else "fit: too few")
    sweep_rows = [(r["p_m"], math.radians(r["alpha_deg"]), args.f1, r["successful_f1_n"]) for r in rows]
    cover, n = fit_coefficients_to_sweep(sweep_rows)
    print(
        f"fit (coverage: most positions inside their successful range): c0, c1, c2 = {cover}, "
        f"{n} of {sum(bool(r['successful_f1_n']) for r in rows)} graspable positions"
    )
    if coeffs and args.save_calibration:
        from spirob_fleet.mission.calibration import CalibrationStore

        store = CalibrationStore(args.save_calibration)
        store.update(
            DEVICE, {"c0": coeffs[0], "c1": coeffs[1], "c2": coeffs[2], "coefficients_fit_samples": samples}
        )
        print(f"stored c0..c2 in {store.path(DEVICE)}")
    if args.fit_out:
        args.fit_out.write_text(
            json.dumps(
                {
                    "coefficients": coeffs,
                    "rows": rows,
                    "calibration": cal,
                    "results": results,
                    "wall_s": time.perf_counter() - t0,
                },
                indent=2,
                default=str,
            )
            + "\n"
        )
        print(f"wrote {args.fit_out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
