"""Figure 2B: a SpiRob against SR-L (gaps −10°) and CC-T (constant curvature), all of one contour.

For each body (spirob_fleet/design/chain.py builds the three from one design) the model gives the
smallest graspable diameter and the graspable workspace (the centres of the objects it can wrap more
than half round) for its own smallest object, as the paper defines it; these are set beside the
paper's 13 / 32 / 60 mm and its CC-T/SpiRob workspace ratio of about 1/5. The paper does not say which
of its robots Figure 2B shows (the CAD of Figure 2A is a 25 cm robot), so every 25 cm robot of
Figure 2D (taper 5°, 10°, 15°) is compared, none chosen. Because a body's graspable set shrinks to a
point at its own smallest object, the ratio is also given for shared objects: 1.1, 1.25 and 1.5 times
CC-T's smallest diameter.

Writes benchmarks/results/design_compare.json and one design_compare_<design>.png per design, and
prints the figures.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from spirob_fleet.commands.design_predict import stiffness_nm_rad  # noqa: E402
from spirob_fleet.design import preset  # noqa: E402
from spirob_fleet.design.chain import VARIANTS, joint_chain  # noqa: E402
from spirob_fleet.design.plots import write_prediction_png  # noqa: E402
from spirob_fleet.design.predict import graspable_points_m, predict_chain  # noqa: E402
from spirob_fleet.design.reach import area_m2  # noqa: E402
from spirob_fleet.provenance import write_result  # noqa: E402

DESIGNS = ("fig2d_taper5", "fig2d_taper10", "fig2d_taper15")
RESULT = ROOT / "benchmarks" / "results" / "design_compare.json"
PAPER_SMALLEST_MM = {"spirob": 13.0, "sr_l": 32.0, "cc_t": 60.0}
PAPER_WORKSPACE_RATIO_CCT = 0.2
"""'The workspace for the CC-T robot is very limited, only about 1/5 of SpiRob.'"""
SHARED_FACTORS = (1.1, 1.25, 1.5)


def compare(name: str, cells: int, tension_n: float) -> tuple[dict, list]:
    design = preset(name)
    stiffness = stiffness_nm_rad(design)
    chains = {v: joint_chain(design, stiffness, v) for v in VARIANTS}
    rows, items = {}, []
    for variant, chain in chains.items():
        prediction, sets = predict_chain(chain, tension_n=tension_n, cells_per_length=cells)
        smallest = prediction.smallest_diameter_m
        rows[variant] = {
            "smallest_mm": None if smallest is None else smallest * 1000,
            "paper_smallest_mm": PAPER_SMALLEST_MM[variant],
            "relative_error": None if smallest is None else smallest * 1000 / PAPER_SMALLEST_MM[variant] - 1,
            "graspable_area_at_own_smallest_m2": prediction.objects[0].area_m2 if prediction.objects else 0.0,
            "tip_workspace_area_m2": prediction.tip_workspace_area_m2,
            "max_load_kg": prediction.max_load_kg,
        }
        items.append((variant, prediction, sets))
    small = [rows[v]["smallest_mm"] for v in VARIANTS]
    order_ok = None not in small and small[0] < small[1] < small[2]
    key = "graspable_area_at_own_smallest_m2"
    own = rows["cc_t"][key] / rows["spirob"][key] if rows["spirob"][key] else None
    shared = {}
    cell = chains["spirob"].length_m / cells
    if rows["cc_t"]["smallest_mm"] is not None:
        for factor in SHARED_FACTORS:
            d = factor * rows["cc_t"]["smallest_mm"] / 1000
            areas = {v: area_m2(graspable_points_m(chains[v], d, cell), cell) for v in VARIANTS}
            shared[f"{factor:g}x_cct_smallest"] = {
                "diameter_mm": d * 1000, "areas_m2": areas,
                "cct_to_spirob": areas["cc_t"] / areas["spirob"] if areas["spirob"] else None,
                "srl_to_spirob": areas["sr_l"] / areas["spirob"] if areas["spirob"] else None,
            }
    return {"variants": rows, "order_spirob_srl_cct": order_ok, "cct_to_spirob_ratio_at_own_smallest": own,
            "paper_ratio": PAPER_WORKSPACE_RATIO_CCT, "shared_objects": shared}, items


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=120, help="grid cells per body length")
    parser.add_argument("--tension-n", type=float, default=100.0)
    args = parser.parse_args()
    out = {"cells_per_length": args.cells, "tension_n": args.tension_n, "designs": {}}
    for name in DESIGNS:
        result, items = compare(name, args.cells, args.tension_n)
        out["designs"][name] = result
        print(f"{name}:")
        for variant, row in result["variants"].items():
            got = "none" if row["smallest_mm"] is None else f"{row['smallest_mm']:.1f} mm"
            err = "" if row["relative_error"] is None else f" ({row['relative_error']:+.0%})"
            print(f"  {variant:6s} smallest {got} vs paper {row['paper_smallest_mm']:g} mm{err}; graspable "
                  f"area at its smallest {row['graspable_area_at_own_smallest_m2'] * 1e4:.1f} cm²; tip "
                  f"workspace {row['tip_workspace_area_m2'] * 1e4:.0f} cm²")
        print(f"  order SpiRob < SR-L < CC-T: {'yes' if result['order_spirob_srl_cct'] else 'NO'}; "
              f"CC-T/SpiRob graspable area at own smallest "
              f"{result['cct_to_spirob_ratio_at_own_smallest'] or 0.0:.4f} "
              f"(paper ≈ {PAPER_WORKSPACE_RATIO_CCT:g})")
        for key, row in result["shared_objects"].items():
            ratio = row["cct_to_spirob"]
            print(f"  shared object {row['diameter_mm']:.0f} mm ({key}): CC-T/SpiRob "
                  f"{'n/a' if ratio is None else f'{ratio:.3f}'}, SR-L/SpiRob "
                  f"{'n/a' if row['srl_to_spirob'] is None else format(row['srl_to_spirob'], '.3f')}")
        png = RESULT.with_name(f"design_compare_{name}.png")
        write_prediction_png(png, items, title=f"Figure 2B bodies of {name}'s contour")
        print(f"wrote {png}")
    write_result(RESULT, out, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
