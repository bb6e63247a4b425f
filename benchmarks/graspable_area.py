"""The graspable area of the octopus grasp (the paper's Figure 3C) on the simulated planar arm.

The right half of the arm's workspace (the side its reaching cable curls it into: y ≥ 0 in the
arm's frame, base at the origin, the arm at rest along +x) on a square grid (5 cm, as the paper's),
with 25, 50 and 100 mm cylinders held in place. At each grid point the octopus_grasp mission runs
(benchmarks/grasp_success.py's trial: fresh arm, calibrated contact threshold, object position from
the scene) once for each holding tension F1⁰ of a sweep; the point is graspable when one of them
grasps and holds. So the map is what the strategy can do at that point with a well-chosen F1⁰; the
F1⁰ rule's job is to choose it (and the sweep is the data the rule is fitted from).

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

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "benchmarks" / "results" / "graspable_area.json"
DEVICE = "planar_arm"
ENVELOPE_BIN_DEG = 2.0
ENVELOPE_F1_N = (2.0, 8.0, 16.0, 24.0)
ENVELOPE_PULL_M = 0.23
"""Reaching cable pulled in the envelope's runs: past straight, the arm curled onto its other side."""
DEFAULT_SIZES_M = (0.025, 0.05, 0.1)
"""The paper's Figure 3C cylinders."""
DEFAULT_F1_N = (5.0, 10.0, 15.0)


def load_grasp_success() -> Any:
    """benchmarks/grasp_success.py as a module (benchmarks/ is not a package)."""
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


def area_points(area: dict[str, Any], size_m: float) -> list[tuple[float, float]]:
    """The grid points graspable for an object of this size: grasped in the maps of both mapped sizes
    around it (in the nearest map outside the mapped range)."""
    sizes = sorted(area["sizes_m"])
    below = [s for s in sizes if s <= size_m + 1e-9]
    above = [s for s in sizes if s >= size_m - 1e-9]
    use = {below[-1] if below else sizes[0], above[0] if above else sizes[-1]}
    sets = [
        {(r["x_m"], r["y_m"]) for r in area["points"] if r["size_m"] == s and r["status"] == "grasped"}
        for s in use
    ]
    return sorted(set.intersection(*sets))


def in_area(area: dict[str, Any], size_m: float, x_m: float, y_m: float) -> bool:
    """Whether (x, y) lies in the cell (grid_m square) of a point graspable for this size."""
    half = area["grid_m"] / 2 + 1e-9
    return any(abs(x_m - x) <= half and abs(y_m - y) <= half for x, y in area_points(area, size_m))


def draw_position(
    rng: np.random.Generator, points: list[tuple[float, float]], grid_m: float
) -> tuple[float, float]:
    """Uniform over the union of the points' cells (equal squares that do not overlap)."""
    x, y = points[int(rng.integers(len(points)))]
    dx, dy = rng.uniform(-grid_m / 2, grid_m / 2, size=2)
    return float(x + dx), float(y + dy)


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
    args = ap.parse_args(argv)
    gs = load_grasp_success()
    t0 = time.perf_counter()
    envelope = workspace_envelope()
    print(f"envelope: {len(envelope['alpha_deg'])} bins, furthest {max(envelope['radius_m']):.3f} m")
    with tempfile.TemporaryDirectory(prefix="area_cal_") as store:
        cal = gs.calibrate(store)
        jobs, points = [], {}
        with gs.ArmAtRest() as rest:
            for size in args.sizes:
                name = f"cylinder:{size:g}"
                obj = gs.object_spec(name, fixed=True)
                for x, y in grid_points(envelope, args.grid_m, size / 2):
                    key = (size, x, y)
                    if rest.overlaps(obj, x, y):
                        points[key] = {"status": "overlaps_arm_at_rest"}
                        continue
                    points[key] = {"status": "tried"}
                    p, alpha = math.hypot(x, y), math.atan2(y, x)
                    for f1 in args.f1:
                        jobs.append(
                            {
                                "store": store,
                                "name": name,
                                "object": obj,
                                "p_m": p,
                                "alpha_rad": alpha,
                                "step": {"c0": f1, "c1": 0.0, "c2": 0.0},
                                "xy": (size, x, y),
                            }
                        )
        print(f"{len(points)} points, {len(jobs)} trials ({len(args.f1)} F1⁰ each), {args.jobs} workers")
        results = gs.run_jobs(jobs, args.jobs)
    for job, res in zip(jobs, results, strict=True):
        entry = points[job["xy"]]
        entry.setdefault("grasped_f1_n", [])
        entry.setdefault("trials", []).append(
            {"f1_n": job["step"]["c0"], "success": res["success"], "reason": res["reason"]}
        )
        if res["success"]:
            entry["grasped_f1_n"].append(job["step"]["c0"])
    rows = []
    for (size, x, y), entry in sorted(points.items()):
        if entry["status"] == "tried":
            entry["status"] = "grasped" if entry["grasped_f1_n"] else "missed"
        rows.append(
            {
                "size_m": size,
                "x_m": x,
                "y_m": y,
                "p_m": round(math.hypot(x, y), 4),
                "alpha_deg": round(math.degrees(math.atan2(y, x)), 2),
                **entry,
            }
        )
    summary = {
        "benchmark": "graspable_area",
        "grid_m": args.grid_m,
        "sizes_m": args.sizes,
        "f1_sweep_n": args.f1,
        "objects": "cylinders, 0.1 m tall, held in place (fixed), as the paper's were handed by a person",
        "envelope": envelope,
        "furthest_graspable": furthest(rows, envelope),
        "calibration": cal,
        "versions": gs.versions(),
        "points": rows,
        "wall_s": time.perf_counter() - t0,
    }
    print_map(rows, args.sizes, args.grid_m)
    for size, f in summary["furthest_graspable"].items():
        print(
            f"{float(size) * 1000:.0f} mm: furthest graspable point p = {f['p_m']} m "
            f"at α = {f['alpha_deg']}°, "
            f"{f['inside_envelope_m']} m inside the envelope there"
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(summary, indent=2) + "\n")
    print(f"wrote {args.out}")
    plot(summary, args.out.with_suffix(".png"))
    return 0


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
            "grasped_points": len(good),
        }
    return out


def print_map(rows: list[dict[str, Any]], sizes: list[float], grid_m: float) -> None:
    """One text map per size: # grasped, . missed, o overlaps the arm at rest (y up, x right)."""
    marks = {"grasped": "#", "missed": ".", "overlaps_arm_at_rest": "o"}
    for size in sizes:
        mine = {(r["x_m"], r["y_m"]): marks[r["status"]] for r in rows if r["size_m"] == size}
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
    fig, axes = plt.subplots(
        1, len(summary["sizes_m"]), figsize=(4.2 * len(summary["sizes_m"]), 3.6), squeeze=False
    )
    colours = {0: "tab:red", 1: "tab:green", 2: "tab:blue"}
    a = np.radians(env["alpha_deg"])
    r = np.asarray(env["radius_m"])
    keep = a >= 0
    for k, (ax, size) in enumerate(zip(axes[0], summary["sizes_m"], strict=True)):
        ax.plot(
            r[keep] * np.cos(a[keep]), r[keep] * np.sin(a[keep]), "k-", lw=1.5, label="workspace envelope"
        )
        pts = [p for p in summary["points"] if p["size_m"] == size]
        for status, style in (
            ("grasped", dict(c=colours.get(k, "tab:purple"), marker="o", s=40)),
            ("missed", dict(facecolors="none", edgecolors="0.6", marker="o", s=30)),
            ("overlaps_arm_at_rest", dict(c="0.8", marker="x", s=20)),
        ):
            sel = [p for p in pts if p["status"] == status]
            if sel:
                ax.scatter(
                    [p["x_m"] for p in sel], [p["y_m"] for p in sel], label=status.replace("_", " "), **style
                )
        ax.plot([0, 0.445], [0, 0], color="0.5", lw=3, alpha=0.4)
        ax.set_title(f"{size * 1000:.0f} mm cylinder")
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="upper left")
    fig.suptitle("Octopus grasp, simulated planar arm: graspable points (cf. paper Fig. 3C)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")


if __name__ == "__main__":
    sys.exit(main())
