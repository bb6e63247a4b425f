"""Figure 2D–G: SpiRobs of taper 5°, 10° and 15° at L = 25 cm and a 5.5 mm tip, predicted by the model.

For each taper (the presets fig2d_taper5/10/15): the tip's workspace area, the graspable area for its
smallest object, the log-spiral fit of the workspace envelope, the smallest and largest graspable
diameters and the load held at 100 N (spirob_fleet/design/grasp.py states the model). Then the trends
the paper reports (smaller taper → larger workspace; larger taper → smaller smallest object, larger
load) and the 15° robot against the paper's 5.6–115 mm and 10 kg at 100 N, each marked within or
outside 20 %.

With `--sim N` it also checks the model against MuJoCo (the paper's Figure 2E check that the interior
is reachable, turned round): N random pairs of cable tensions, drawn from a seed (fresh and printed
unless given), curl the 10° robot in the sim; the share of the settled tips that fall inside the
predicted reachable set is reported.

Writes benchmarks/results/taper_study.json and taper_study.png and prints the figures.
"""

from __future__ import annotations

import argparse
import math
import secrets
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from spirob_fleet.commands.design_predict import stiffness_nm_rad  # noqa: E402
from spirob_fleet.design import preset  # noqa: E402
from spirob_fleet.design.chain import joint_chain  # noqa: E402
from spirob_fleet.design.grasp import best_hold  # noqa: E402
from spirob_fleet.design.plots import write_prediction_png  # noqa: E402
from spirob_fleet.design.predict import predict_chain  # noqa: E402
from spirob_fleet.provenance import write_result  # noqa: E402
from spirob_fleet.sim.spiral_fit import fit_log_spiral  # noqa: E402

PRESETS = ("fig2d_taper5", "fig2d_taper10", "fig2d_taper15")
RESULT = ROOT / "benchmarks" / "results" / "taper_study.json"
PAPER_15 = {"smallest_mm": 5.6, "largest_mm": 115.0, "load_kg": 10.0, "tension_n": 100.0, "mass_g": 38.4}
"""Figure 2G and the main text: the 15° robot grasps 5.6–115 mm and holds 10 kg at 100 N, weighing 38.4 g."""
TOLERANCE = 0.20


def _versus(model: float, paper: float) -> dict[str, float | bool]:
    rel = model / paper - 1.0
    return {"model": model, "paper": paper, "relative_error": rel, "within_20pct": abs(rel) <= TOLERANCE}


def sim_check(name: str, samples: int, seed: int, cells: int) -> dict:
    """Share of sim tips (random tension pairs, short settle) inside the model's reachable set."""
    from spirob_fleet.backends.sim import create
    from spirob_fleet.cable import CableCommand, CableMode
    from spirob_fleet.design.reach import tip_points_m
    from spirob_fleet.device_config import DeviceConfig

    design = preset(name)
    chain = joint_chain(design, stiffness_nm_rad(design))
    cell = chain.length_m / cells
    tips = tip_points_m(chain, cell)
    tips = np.vstack([tips, tips * np.array([1.0, -1.0])])
    rng = np.random.default_rng(seed)
    limits = {"min_length_m": -2.0, "max_length_m": 1.0, "max_speed_m_s": 0.5, "max_tension_n": 60.0}
    config = DeviceConfig.model_validate({
        "name": "taper_check", "kind": "cable_group", "design": name,
        # GM6020 and a 15 mm spool: the paper's 2-cable terminal (Materials and methods)
        "cables": [{"name": n, "motor": "GM6020", "spool_radius_m": 0.015, "limits": limits}
                   for n in ("left", "right")],
    })
    inside, distances, landed = 0, [], []
    for _ in range(samples):
        left, right = rng.uniform(0.0, 30.0, size=2)
        group = create(config)
        try:
            group.poll(0.0)
            rest = group.body_points()[:, :2].copy()
            group.activate()
            group.command([CableCommand(cable="left", mode=CableMode.FORCE, setpoint=float(left)),
                           CableCommand(cable="right", mode=CableMode.FORCE, setpoint=float(right))])
            group.poll(1.5)
            points = group.body_points()[:, :2]
        finally:
            group.close()
        moved = np.hypot(*(points - rest).T)
        tip_i, base_i = 0, len(points) - 1  # body_points: each unit's tip-side joint, tip first
        if moved[base_i] > 0.5 * cell:
            raise RuntimeError(f"the base unit moved {moved[base_i] * 1000:.1f} mm: not clamped as modelled")
        base = rest[base_i]
        axis = rest[tip_i] - base
        axis /= np.linalg.norm(axis)
        normal = np.array([-axis[1], axis[0]])
        rel = points[tip_i] - base
        # the sim's straight body is its units' chords plus the base mount: compare in the model's frame
        tip_model = np.array([rel @ axis, rel @ normal]) - np.array([np.linalg.norm(rest[tip_i] - base)
                                                                       - chain.length_m, 0.0])
        d = float(np.hypot(*(tips - tip_model).T).min())
        distances.append(d)
        landed.append(tip_model.tolist())
        inside += d < 1.5 * cell
    return {"design": name, "samples": samples, "seed": seed, "tension_range_n": [0.0, 30.0], "settle_s": 1.5,
            "inside_share": inside / samples, "cell_m": cell,
            "distance_to_set_m_p50": float(np.percentile(distances, 50)),
            "distance_to_set_m_max": float(max(distances)), "tips_m": landed}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tension-n", type=float, default=100.0)
    parser.add_argument("--cells", type=int, default=150, help="grid cells per body length")
    parser.add_argument("--sim", type=int, default=0, help="MuJoCo check with this many random tension pairs")
    parser.add_argument("--seed", type=int, help="seed of the sim check (fresh and printed by default)")
    args = parser.parse_args()
    rows, items = {}, []
    for name in PRESETS:
        design = preset(name)
        chain = joint_chain(design, stiffness_nm_rad(design))
        t0 = time.perf_counter()
        prediction, sets = predict_chain(chain, tension_n=args.tension_n, cells_per_length=args.cells)
        fit = fit_log_spiral(sets.envelope_m[0])
        rows[name] = {
            "taper_deg": math.degrees(design.phi_rad), "b": design.b, "n_units": design.n_units,
            "mass_kg": design.mass_kg,
            "tip_workspace_area_m2": prediction.tip_workspace_area_m2,
            "graspable_area_at_smallest_m2": prediction.objects[0].area_m2 if prediction.objects else 0.0,
            "envelope_fit": {"b": abs(fit.b), "rms_log_residual": fit.rms_log_residual, "turns": fit.turns},
            "smallest_mm": (prediction.smallest_diameter_m or math.nan) * 1000,
            "largest_mm": (prediction.largest_diameter_m or math.nan) * 1000,
            "range_has_gaps": prediction.range_has_gaps,
            "max_load_kg": prediction.max_load_kg,
            "load_kg_at": {f"{d * 1000:g}mm": best_hold(chain, d, args.tension_n).load_kg
                           for d in (0.02, 0.05, 0.1)},
            "load_curve": [(p.diameter_m, p.load_kg) for p in prediction.load_curve],
            "seconds": time.perf_counter() - t0,
        }
        items.append((name, prediction, sets))
        r = rows[name]
        print(f"{name}: taper {r['taper_deg']:.1f}°, {r['n_units']} units, {r['mass_kg'] * 1000:.1f} g | tip "
              f"workspace {r['tip_workspace_area_m2'] * 1e4:.0f} cm², graspable at smallest "
              f"{r['graspable_area_at_smallest_m2'] * 1e4:.0f} cm² | envelope log spiral b = "
              f"{r['envelope_fit']['b']:.3f}, rms ln ρ {r['envelope_fit']['rms_log_residual']:.3f} | grasps "
              f"{r['smallest_mm']:.1f}–{r['largest_mm']:.1f} mm | max load {r['max_load_kg']:.2f} kg at "
              f"{args.tension_n:g} N; at 20/50/100 mm: "
              + "/".join(f"{v:.2f}" for v in r["load_kg_at"].values()) + " kg")
    seq = [rows[n] for n in PRESETS]
    trends = {
        "workspace_shrinks_with_taper": seq[0]["tip_workspace_area_m2"] > seq[1]["tip_workspace_area_m2"]
        > seq[2]["tip_workspace_area_m2"],
        "graspable_workspace_shrinks_with_taper": seq[0]["graspable_area_at_smallest_m2"]
        > seq[1]["graspable_area_at_smallest_m2"] > seq[2]["graspable_area_at_smallest_m2"],
        "smallest_object_shrinks_with_taper": seq[0]["smallest_mm"] > seq[1]["smallest_mm"]
        > seq[2]["smallest_mm"],
        "max_load_grows_with_taper": seq[0]["max_load_kg"] < seq[1]["max_load_kg"] < seq[2]["max_load_kg"],
        "load_at_50mm_grows_with_taper": seq[0]["load_kg_at"]["50mm"] < seq[1]["load_kg_at"]["50mm"]
        < seq[2]["load_kg_at"]["50mm"],
    }
    r15 = rows["fig2d_taper15"]
    versus = {
        "smallest_mm": _versus(r15["smallest_mm"], PAPER_15["smallest_mm"]),
        "largest_mm": _versus(r15["largest_mm"], PAPER_15["largest_mm"]),
        "max_load_kg": _versus(r15["max_load_kg"], PAPER_15["load_kg"]),
    }
    # not a result: spec.py's fill_fraction (0.11) was chosen to make this robot weigh the paper's 38.4 g
    calibrated = {"mass_g": _versus(r15["mass_kg"] * 1000, PAPER_15["mass_g"])}
    print("trends: " + ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in trends.items()))
    for key, v in versus.items():
        print(f"15° robot {key}: model {v['model']:.2f} vs paper {v['paper']:g} ({v['relative_error']:+.0%}) "
              f"{'within' if v['within_20pct'] else 'OUTSIDE'} 20 %")
    print(f"15° robot mass {calibrated['mass_g']['model']:.1f} g vs paper 38.4 g: calibrated "
          "(fill fraction), not a prediction")
    out = {"tension_n": args.tension_n, "cells_per_length": args.cells, "designs": rows, "trends": trends,
           "taper15_vs_paper": versus, "taper15_calibrated_to_paper": calibrated, "paper": PAPER_15}
    if args.sim:
        seed = args.seed if args.seed is not None else secrets.randbits(32)
        print(f"sim check: {args.sim} random tension pairs on fig2d_taper10, seed {seed}")
        check = sim_check("fig2d_taper10", args.sim, seed, args.cells)
        print(f"  {check['inside_share']:.0%} of the sim's settled tips inside the predicted set "
              f"(distance to it: median {check['distance_to_set_m_p50'] * 1000:.1f} mm, "
              f"max {check['distance_to_set_m_max'] * 1000:.1f} mm; "
              f"a cell is {check['cell_m'] * 1000:.1f} mm)")
        out["sim_check"] = check
    png = RESULT.with_suffix(".png")
    write_prediction_png(png, items, title=f"taper study (L = 25 cm, tip 5.5 mm, {args.tension_n:g} N)")
    print(f"wrote {png}")
    write_result(RESULT, out, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
