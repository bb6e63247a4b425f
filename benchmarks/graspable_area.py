"""The graspable area of the octopus grasp (the paper's Figure 3C) on the simulated planar arm.

The right half of the arm's workspace (the side its reaching cable curls it into: y ≥ 0 in the
arm's frame, base at the origin, the arm at rest along +x) on a square grid (5 cm, as the paper's),
with 25, 50 and 100 mm cylinders held in place. At each grid point the octopus_grasp mission runs
(benchmarks/grasp_success.py's trial: fresh arm, calibrated contact threshold, object position from
the scene) once for each holding tension F1⁰ of a sweep; the point is graspable when one of them
grasps and holds. So the map is what the strategy can do at that point with a well-chosen F1⁰; the
F1⁰ rule's job is to choose it (and the sweep is the data the rule is fitted from).

Where the map's boundary runs (a grasped point beside one that is not: missed, overlapping the arm
at rest, or outside the envelope), a 5 cm cell says "graspable" or not up to 2.5 cm past what was
tried; those cells are refined ("finer where it helps"): each is split into four 2.5 cm quarter
cells whose centres are tried too (the strategy's own F1⁰ first, the rest of the sweep if it missed),
so the area is drawn from the model at 2.5 cm along its boundary (benchmarks/graspable_cells.py).

Points are not tried when the object overlaps the arm at rest (the scene refuses it) or lies wholly
outside the workspace envelope (nothing of the arm can touch it). The envelope is the outer boundary
of every point of the arm's body over its motions: at rest, packing, and reaching with no object at
several F1⁰ until the reaching cable is pulled 0.23 m (the arm curled past straight onto its other
side), binned by polar angle.

    .venv/bin/python benchmarks/graspable_area.py               # writes results/graspable_area.{json,png}
    .venv/bin/python benchmarks/graspable_area.py --grid-m 0.025 --sizes 0.05

The PNG is drawn with matplotlib (locked with the test extra).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import argparse  # noqa: E402
import importlib.util  # noqa: E402
import itertools  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from spirob_fleet.provenance import write_result  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "benchmarks" / "results" / "graspable_area.json"
DEVICE = "planar_arm"
ENVELOPE_BIN_DEG = 2.0
ENVELOPE_F1_N = (2.0, 8.0, 16.0, 24.0)
ENVELOPE_PULL_M = 0.23
"""Reaching cable pulled in the envelope's runs: past straight, the arm curled onto its other side."""
DEFAULT_SIZES_M = (0.025, 0.05, 0.1)
"""The paper's Figure 3C cylinders. grasp_success.py --random draws 20–110 mm and takes a size outside
the mapped range from the nearest map (20–25 mm: the 25 mm one; 100–110 mm: the 100 mm one);
`--add --sizes 0.02 0.11` maps the range's ends into the same map, so that no draw extrapolates."""
DEFAULT_F1_N = (5.0, 10.0, 15.0, 20.0, 25.0, 30.0)
"""The holding tensions tried, up to the grasp's own tension (octopus_grasp's 30 N; a GM6020 at its 3 A
on a 15 mm-radius spool pulls 0.741 N·m/A × 3 A / 0.015 m ≈ 148 N, the device file's limit is 100 N).
A 5–15 N sweep (ec3ff19) left out the points near the base and along the upper edge that only
20–30 N grasp: 66 of the 174 grasped points of the 5–30 N map."""


def load_grasp_success() -> Any:
    """benchmarks/grasp_success.py as a module (benchmarks/ is not a package)."""
    if "grasp_success" in sys.modules:
        return sys.modules["grasp_success"]
    spec = importlib.util.spec_from_file_location("grasp_success", ROOT / "benchmarks" / "grasp_success.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["grasp_success"] = module  # the worker processes (forked) unpickle its functions by name
    spec.loader.exec_module(module)
    return module


def workspace_envelope() -> dict[str, list[float]]:
    """Largest radius (m) of any body point in each ENVELOPE_BIN_DEG polar bin, over the arm's motions."""
    from spirob_fleet.cable.models import CableMode
    from spirob_fleet.mission.local import LocalFleet
    from spirob_fleet.mission.port import cable_command

    points = []
    for f1_n in ENVELOPE_F1_N:
        with LocalFleet.from_files([ROOT / "devices" / "planar_arm.yaml"]) as fleet:
            fleet.activate(DEVICE)
            points.append(np.asarray(fleet.body_points(DEVICE)))
            fleet.set_cables(
                DEVICE, [cable_command(0, CableMode.FORCE, 15.0), cable_command(1, CableMode.FORCE, 0.5)]
            )
            for _ in range(30):
                fleet.sleep(0.05)
                points.append(np.asarray(fleet.body_points(DEVICE)))
            fleet.set_cables(
                DEVICE, [cable_command(0, CableMode.FORCE, f1_n), cable_command(1, CableMode.SPEED, -0.02)]
            )
            start_m = fleet.state(DEVICE).cables[1].length_m
            while start_m - fleet.state(DEVICE).cables[1].length_m < ENVELOPE_PULL_M and fleet.now_s() < 25:
                fleet.sleep(0.02)
                points.append(np.asarray(fleet.body_points(DEVICE)))
    pts = np.concatenate(points)
    angle = np.degrees(np.arctan2(pts[:, 1], pts[:, 0]))
    radius = np.hypot(pts[:, 0], pts[:, 1])
    edges = np.arange(-180.0, 180.0 + 1e-9, ENVELOPE_BIN_DEG)
    centres, radii = [], []
    for lo, hi in itertools.pairwise(edges):
        inside = (angle >= lo) & (angle < hi)
        if inside.any():
            centres.append(float((lo + hi) / 2))
            radii.append(float(radius[inside].max()))
    return {"alpha_deg": centres, "radius_m": radii}


def envelope_radius_m(envelope: dict[str, list[float]], alpha_rad: float) -> float:
    """The envelope's radius at polar angle alpha (0 where the arm never goes)."""
    deg = math.degrees(alpha_rad)
    a, r = np.asarray(envelope["alpha_deg"]), np.asarray(envelope["radius_m"])
    if deg < a[0] - ENVELOPE_BIN_DEG or deg > a[-1] + ENVELOPE_BIN_DEG:
        return 0.0
    return float(np.interp(deg, a, r))


def grid_points(
    envelope: dict[str, list[float]], grid_m: float, radius_m: float
) -> list[tuple[float, float]]:
    """Grid points (x, y ≥ 0) where an object of this radius reaches into the envelope."""
    reach = max(envelope["radius_m"]) + radius_m
    n = math.floor(reach / grid_m + 1e-9)
    out = []
    for i in range(-n, n + 1):
        for j in range(0, n + 1):
            x, y = i * grid_m, j * grid_m
            p = math.hypot(x, y)
            if p > 1e-9 and p - radius_m <= envelope_radius_m(envelope, math.atan2(y, x)):
                out.append((round(x, 4), round(y, 4)))
    return out


def load_map(path: Path = RESULT) -> dict[str, Any]:
    """A map written by this script; SystemExit with what to run if there is none."""
    if not path.exists():
        raise SystemExit(f"no graspable-area map at {path}: run `python benchmarks/graspable_area.py` first")
    return json.loads(path.read_text())


def _cells() -> Any:
    """benchmarks/graspable_cells.py (the area as cells: refinement, draws, membership)."""
    return load_grasp_success()._sibling("graspable_cells")


def area_points(area: dict[str, Any], size_m: float) -> list[tuple[float, float]]:
    """The graspable cells (centres) for an object of this size (graspable_cells.area_points)."""
    return _cells().area_points(area, size_m)


def in_area(area: dict[str, Any], size_m: float, x_m: float, y_m: float) -> bool:
    """Whether (x, y) lies in a cell graspable for this size."""
    return _cells().in_area(area, size_m, x_m, y_m)


def draw_position(
    rng: np.random.Generator, points: list[tuple[float, float]], side_m: float
) -> tuple[float, float]:
    """Uniform over the union of the points' cells (squares of side_m)."""
    return _cells().draw_position(rng, points, side_m)


def cell_m(area: dict[str, Any]) -> float:
    """The side of the area's cells (m)."""
    return _cells().cell_m(area)


STRATEGY_F1_N = 15.0
"""The octopus strategy's default F1⁰ (octopus_rule.SIM_MAP_COEFFS): refined quarters try it first."""


def try_points(
    gs: Any,
    rest: Any,
    store: str,
    where: dict[float, list],
    first_f1: list[float],
    later_f1: list[float],
    workers: int,
    envelope: dict[str, list[float]],
    refined_cell_m: float | None,
) -> list[dict[str, Any]]:
    """Map rows for the points of each size: those overlapping the arm at rest or wholly outside the
    envelope are marked so; the others are grasped with each F1⁰ of first_f1, and those that missed
    all of them with each of later_f1. `where` gives (x, y) points, or (quarter, parent) pairs when
    refining (rows then carry refined, parent_x_m, parent_y_m)."""
    entries: dict[tuple, dict[str, Any]] = {}
    todo = []
    for size, items in where.items():
        name = f"cylinder:{size:g}"
        obj = gs.object_spec(name, fixed=True)
        for item in items:
            (x, y), parent = (item, None) if refined_cell_m is None else item
            entry: dict[str, Any] = {"size_m": size, "x_m": x, "y_m": y}
            entry.update(p_m=round(math.hypot(x, y), 4), alpha_deg=round(math.degrees(math.atan2(y, x)), 2))
            if parent is not None:
                entry.update(refined=True, parent_x_m=parent[0], parent_y_m=parent[1], cell_m=refined_cell_m)
            entries[(size, x, y)] = entry
            if math.hypot(x, y) - size / 2 > envelope_radius_m(envelope, math.atan2(y, x)):
                entry["status"] = "outside_envelope"
            elif rest.overlaps(obj, x, y):
                entry["status"] = "overlaps_arm_at_rest"
            else:
                entry.update(status="tried", grasped_f1_n=[], trials=[])
                todo.append((size, x, y, name, obj))
    for f1_values in (first_f1, later_f1):
        jobs = [
            {
                "store": store,
                "name": name,
                "object": obj,
                "p_m": math.hypot(x, y),
                "alpha_rad": math.atan2(y, x),
                "step": {"c0": f1, "c1": 0.0, "c2": 0.0},
                "xy": (size, x, y),
            }
            for size, x, y, name, obj in todo
            if not entries[(size, x, y)]["grasped_f1_n"]
            for f1 in f1_values
        ]
        if not jobs:
            continue
        kind = "refined quarter" if refined_cell_m else "grid"
        print(f"{len(jobs)} {kind} trials (F1⁰ {f1_values} N), {workers} workers")
        for job, res in zip(jobs, gs.run_jobs(jobs, workers), strict=True):
            entry = entries[job["xy"]]
            entry["trials"].append(
                {"f1_n": job["step"]["c0"], "success": res["success"], "reason": res["reason"]}
            )
            if res["success"]:
                entry["grasped_f1_n"].append(job["step"]["c0"])
    for entry in entries.values():
        if entry["status"] == "tried":
            entry["status"] = "grasped" if entry["grasped_f1_n"] else "missed"
    return sorted(entries.values(), key=lambda e: (e["size_m"], e["x_m"], e["y_m"]))


def main(argv: list[str] | None = None) -> int:
    """Map the graspable points, print the map, write the JSON (and the PNG)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--sizes", nargs="+", type=float, default=list(DEFAULT_SIZES_M), help="cylinder diameters (m)"
    )
    ap.add_argument("--grid-m", type=float, default=0.05)
    ap.add_argument("--f1", nargs="+", type=float, default=list(DEFAULT_F1_N), help="F1⁰ sweep (N)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=RESULT)
    ap.add_argument(
        "--add",
        action="store_true",
        help="map --sizes into the map at --out (its grid, sweep and envelope), keeping its other sizes",
    )
    ap.add_argument(
        "--save-calibration",
        type=Path,
        metavar="DIR",
        help="store the map's F1⁰ rule (octopus_map.py) in the planar arm's calibration in DIR "
        "(e.g. calibration), where octopus_grasp reads it",
    )
    ap.add_argument(
        "--no-run", action="store_true", help="with --save-calibration: store the map already at --out"
    )
    args = ap.parse_args(argv)
    gs = load_grasp_success()
    if args.no_run:
        if args.save_calibration is None:
            raise SystemExit("--no-run only goes with --save-calibration DIR")
        _save_calibration(gs, args.out, args.save_calibration)
        return 0
    t0 = time.perf_counter()
    before = load_map(args.out) if args.add else None
    if before is not None:
        args.grid_m, args.f1 = before["grid_m"], before["f1_sweep_n"]
    envelope = before["envelope"] if before is not None else workspace_envelope()
    print(f"envelope: {len(envelope['alpha_deg'])} bins, furthest {max(envelope['radius_m']):.3f} m")
    cells = _cells()
    with tempfile.TemporaryDirectory(prefix="area_cal_") as store, gs.ArmAtRest() as rest:
        cal = gs.calibrate(store, f1_values_n=list(args.f1))  # the runs hold each F1⁰ of the sweep
        coarse = {
            size: [c for c in grid_points(envelope, args.grid_m, size / 2) if c[0] ** 2 + c[1] ** 2 > 0]
            for size in args.sizes
        }
        rows = try_points(gs, rest, store, coarse, args.f1, [], args.jobs, envelope, None)
        # the boundary cells, split into quarters; a quarter first tries the strategy's own F1⁰ (the
        # sweep value nearest it), then the rest of the sweep if that missed: graspable = any grasped
        first = min(args.f1, key=lambda f: abs(f - STRATEGY_F1_N))
        later = [f for f in args.f1 if f != first]
        quarters = {
            size: [
                (q, parent)
                for parent in cells.boundary_cells(rows, size, args.grid_m)
                for q in cells.quarters(*parent, args.grid_m)
            ]
            for size in args.sizes
        }
        rows += try_points(gs, rest, store, quarters, [first], later, args.jobs, envelope, args.grid_m / 2)
    calibrations = [{"sizes_m": args.sizes, **cal}]
    if before is not None:  # each run calibrates its own threshold, as every benchmark run does
        rows = [r for r in before["points"] if r["size_m"] not in args.sizes] + rows
        calibrations = before.get("calibrations", [{"sizes_m": before["sizes_m"], **before["calibration"]}])
        calibrations = [*calibrations, {"sizes_m": args.sizes, **cal}]
        args.sizes = sorted(set(before["sizes_m"]) | set(args.sizes))
    summary = {
        "benchmark": "graspable_area",
        "grid_m": args.grid_m,
        "sizes_m": args.sizes,
        "f1_sweep_n": args.f1,
        "objects": "cylinders, 0.1 m tall, held in place (fixed), as the paper's were handed by a person",
        "envelope": envelope,
        "furthest_graspable": furthest(rows, envelope),
        "calibration": cal,
        "calibrations": calibrations,
        "points": rows,
        "wall_s": time.perf_counter() - t0 + (before["wall_s"] if before is not None else 0.0),
    }
    summary["cell_m"] = cells.cell_m(summary)
    summary["area_m2"] = {str(s): round(cells.area_m2(summary, s), 5) for s in args.sizes}
    print_map(rows, args.sizes, args.grid_m)
    for size, a in summary["area_m2"].items():
        n = sum(r["size_m"] == float(size) and r.get("refined", False) for r in rows)
        print(f"{float(size) * 1000:.0f} mm: graspable area {a * 1e4:.0f} cm² ({n} refined quarter cells)")
    for size, f in summary["furthest_graspable"].items():
        print(
            f"{float(size) * 1000:.0f} mm: furthest graspable point p = {f['p_m']} m "
            f"at α = {f['alpha_deg']}°, "
            f"{f['inside_envelope_m']} m inside the envelope there"
        )
    write_result(args.out, summary, indent=2)
    plot(summary, args.out.with_suffix(".png"))
    if args.save_calibration is not None:
        _save_calibration(gs, args.out, args.save_calibration)
    return 0


def _save_calibration(gs: Any, area_path: Path, store_dir: Path) -> None:
    """Store the map at area_path as the planar arm's F1⁰ rule in the calibration in store_dir."""
    print(f"stored the F1⁰ map rule of {gs.store_f1_map(str(store_dir), area_path)} in {store_dir}")


def furthest(rows: list[dict[str, Any]], envelope: dict[str, list[float]]) -> dict[str, Any]:
    """Per size: the graspable point furthest from the base, and how far inside the envelope it lies."""
    out = {}
    for size in sorted({r["size_m"] for r in rows}):
        good = [r for r in rows if r["size_m"] == size and r["status"] == "grasped"]
        if not good:
            out[str(size)] = {"p_m": None, "alpha_deg": None, "inside_envelope_m": None, "grasped_points": 0}
            continue
        best = max(good, key=lambda r: r["p_m"])
        edge = envelope_radius_m(envelope, math.radians(best["alpha_deg"]))
        out[str(size)] = {
            "p_m": best["p_m"],
            "alpha_deg": best["alpha_deg"],
            "inside_envelope_m": round(edge - best["p_m"], 4),
            "mean_inside_envelope_m": round(
                float(
                    np.mean(
                        [envelope_radius_m(envelope, math.radians(r["alpha_deg"])) - r["p_m"] for r in good]
                    )
                ),
                4,
            ),
            "min_inside_envelope_m": round(
                min(envelope_radius_m(envelope, math.radians(r["alpha_deg"])) - r["p_m"] for r in good), 4
            ),
            "grasped_points": len(good),
        }
    return out


def print_map(rows: list[dict[str, Any]], sizes: list[float], grid_m: float) -> None:
    """One text map per size (the coarse grid): # grasped, . missed, o overlaps the arm at rest (y up,
    x right)."""
    marks = {"grasped": "#", "missed": ".", "overlaps_arm_at_rest": "o", "outside_envelope": " "}
    for size in sizes:
        mine = {
            (r["x_m"], r["y_m"]): marks[r["status"]]
            for r in rows
            if r["size_m"] == size and not r.get("refined")
        }
        if not mine:
            continue
        xs = sorted({x for x, _ in mine})
        ys = sorted({y for _, y in mine}, reverse=True)
        print(
            f"\n{size * 1000:.0f} mm cylinder (# grasped, . missed, o overlaps the arm at rest), "
            f"x {xs[0]:+.2f} … {xs[-1]:+.2f} m"
        )
        for y in ys:
            print(f"  y={y:4.2f} " + " ".join(mine.get((x, y), " ") for x in xs))


def plot(summary: dict[str, Any], path: Path) -> None:
    """The map as the paper's Figure 3C: grasped points per size, the envelope as a black line."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("no matplotlib: PNG not written (./scripts/bootstrap installs it)")
        return
    env = summary["envelope"]
    n = len(summary["sizes_m"])
    cols = min(n, 3)
    fig, grid = plt.subplots(
        (n + cols - 1) // cols, cols, figsize=(4.6 * cols, 2.6 * ((n + cols - 1) // cols))
    )
    axes = np.atleast_1d(grid).ravel()
    for ax in axes[n:]:
        ax.set_visible(False)
    colours = dict(enumerate(("tab:orange", "tab:red", "tab:green", "tab:blue", "tab:purple")))
    a = np.radians(env["alpha_deg"])
    r = np.asarray(env["radius_m"])
    keep = a >= 0
    for k, (ax, size) in enumerate(zip(axes[:n], summary["sizes_m"], strict=True)):
        ax.plot(
            r[keep] * np.cos(a[keep]), r[keep] * np.sin(a[keep]), "k-", lw=1.5, label="workspace envelope"
        )
        side = summary.get("cell_m", summary["grid_m"] / 2)
        for cx, cy in _cells().area_points(summary, size):
            ax.add_patch(
                plt.Rectangle(
                    (cx - side / 2, cy - side / 2),
                    side,
                    side,
                    color=colours.get(k, "tab:purple"),
                    alpha=0.15,
                    lw=0,
                )
            )
        pts = [p for p in summary["points"] if p["size_m"] == size]
        for refined in (False, True):
            for status, style in (
                ("grasped", dict(c=colours.get(k, "tab:purple"), marker="o", s=40)),
                ("missed", dict(facecolors="none", edgecolors="0.6", marker="o", s=30)),
                ("overlaps_arm_at_rest", dict(c="0.8", marker="x", s=20)),
            ):
                sel = [p for p in pts if p["status"] == status and bool(p.get("refined")) == refined]
                if sel:
                    style = {**style, "s": style["s"] * (0.35 if refined else 1.0)}
                    label = None if refined else status.replace("_", " ")
                    ax.scatter([p["x_m"] for p in sel], [p["y_m"] for p in sel], label=label, **style)
        ax.plot([0, 0.445], [0, 0], color="0.5", lw=3, alpha=0.4)
        ax.set_title(f"{size * 1000:.0f} mm cylinder")
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper left")
    fig.suptitle("Octopus grasp, simulated planar arm: graspable points (cf. paper Fig. 3C)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")


if __name__ == "__main__":
    sys.exit(main())
