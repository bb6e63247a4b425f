"""PNG plots of predictions in the paper's layout: workspaces (Figure 2B/2E) beside load vs size (2F).

matplotlib is an optional dependency (the `test` extra); it is imported when a plot is drawn, and its
object API is used (no pyplot state).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from spirob_fleet.design.predict import Prediction, PredictionSets
from spirob_fleet.errors import ConfigError

_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def _figure(width_in: float, height_in: float):
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise ConfigError(
            "plots need matplotlib, which is not installed",
            hint="install the test extra (./scripts/bootstrap does), or leave out --png",
        ) from None
    fig = Figure(figsize=(width_in, height_in), dpi=120)
    FigureCanvasAgg(fig)
    return fig


def write_prediction_png(path: str | Path, items: Sequence[tuple[str, Prediction, PredictionSets]],
                         *, title: str = "") -> Path:
    """One PNG: every item's tip workspace (dots, envelope lines) and graspable set of its smallest
    object on the left (as Figure 2B/2E), load against object diameter on the right (as Figure 2F)."""
    fig = _figure(12.0, 5.2)
    ws, load = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    for i, (label, pred, sets) in enumerate(items):
        colour = _COLOURS[i % len(_COLOURS)]
        mm = 1000.0
        step = max(1, len(sets.tip_m) // 4000)
        ws.scatter(sets.tip_m[::step, 0] * mm, sets.tip_m[::step, 1] * mm, s=0.3, color=colour, alpha=0.15)
        for env in sets.envelope_m:
            ws.plot(env[:, 0] * mm, env[:, 1] * mm, color=colour, lw=1.2)
        if pred.smallest_diameter_m is not None:
            grasp = next(iter(sets.graspable_m.values()))
            step = max(1, len(grasp) // 3000)
            ws.scatter(grasp[::step, 0] * mm, grasp[::step, 1] * mm, s=1.0, color=colour, alpha=0.6,
                       label=f"{label}: graspable, d = {pred.smallest_diameter_m * mm:.1f} mm")
        if pred.load_curve:
            load.plot([p.diameter_m * mm for p in pred.load_curve], [p.load_kg for p in pred.load_curve],
                      color=colour, marker="o", ms=3,
                      label=f"{label} ({pred.mass_kg * 1000:.1f} g, {pred.tension_n:g} N)")
    ws.plot([0.0], [0.0], "k^", ms=8)
    ws.set_aspect("equal")
    ws.set_xlabel("x (mm, along the straight body)")
    ws.set_ylabel("y (mm)")
    ws.set_title("workspace: tip (dots, envelope) and graspable centres")
    ws.legend(fontsize=7, loc="lower left", markerscale=6)
    load.set_xscale("log")
    load.set_yscale("log")
    load.set_xlabel("object diameter (mm)")
    load.set_ylabel("load held (kg)")
    load.set_title("load vs object size (frictionless hook model)")
    load.grid(True, which="both", alpha=0.3)
    load.legend(fontsize=7)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path
