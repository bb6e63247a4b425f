"""Predictions for one design: workspace, graspable sets, smallest/largest object and load (Figure 2).

All of it comes from the joint-link chain (`chain.py`), its reachable sets (`reach.py`) and the wrap
and hook model (`grasp.py`); the assumptions are stated there. `predict` returns the figures as a
frozen model (the JSON of `spirob-fleet design --predict`) and the point sets behind them (for plots).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict

from spirob_fleet.design.chain import JointChain, Variant, joint_chain
from spirob_fleet.design.grasp import best_hold, grasp_range, wraps
from spirob_fleet.design.model import SpiralDesign
from spirob_fleet.design.reach import area_m2, envelope_m, reachable_points_m, tip_points_m
from spirob_fleet.errors import DesignError

DEFAULT_TENSION_N = 100.0
"""Figure 2F's maximum actuation force."""
DEFAULT_CELLS_PER_LENGTH = 150
"""Grid resolution of the reachable sets: cells per body length (area error ≈ a cell per boundary cell)."""
LOAD_CURVE_POINTS = 24
_INSIDE = 1.0 + 1e-6  # a hair inside the grasp range's edges, where the wrap just covers π


class ObjectWorkspace(BaseModel):
    """The positions at which an object of one diameter can be grasped."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    diameter_m: float
    graspable: bool
    area_m2: float


class LoadPoint(BaseModel):
    """The load held at one object diameter, and which units wrap it."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    diameter_m: float
    load_n: float
    load_kg: float
    wrap_units: tuple[int, int] | None


class Prediction(BaseModel):
    """The figures of one design's predictions (SI units)."""

    model_config = ConfigDict(frozen=True, extra="forbid")
    design: str
    variant: Variant
    tension_n: float
    mass_kg: float
    tip_workspace_area_m2: float
    smallest_diameter_m: float | None
    largest_diameter_m: float | None
    range_has_gaps: bool
    objects: tuple[ObjectWorkspace, ...]
    load_curve: tuple[LoadPoint, ...]
    max_load_kg: float
    max_load_to_weight: float
    cell_m: float
    model: str = "joint-link chain with bend limits; wrap > π; frictionless hook (design/grasp.py)"


@dataclass(frozen=True, slots=True, eq=False)
class PredictionSets:
    """The point sets behind a prediction, in the base frame (base at the origin, body along +x)."""

    tip_m: np.ndarray
    envelope_m: tuple[np.ndarray, np.ndarray]
    graspable_m: dict[float, np.ndarray]


def graspable_points_m(chain: JointChain, diameter_m: float, cell_m: float) -> np.ndarray:
    """Centres of the discs of this diameter that the body can grasp (both curling sides)."""
    seeds: dict[int, np.ndarray] = {}
    for wrap in wraps(chain, diameter_m):
        seeds.setdefault(wrap.last_unit, np.array([wrap.centre_in_unit_m]))
    one_side = reachable_points_m(chain, seeds, cell_m)
    return np.vstack([one_side, one_side * np.array([1.0, -1.0])])


def load_curve(chain: JointChain, tension_n: float, smallest_m: float, largest_m: float,
               points: int = LOAD_CURVE_POINTS) -> tuple[LoadPoint, ...]:
    """Load held against diameter over the grasp range (log-spaced, edges included)."""
    out = []
    for d in np.geomspace(smallest_m * _INSIDE, largest_m / _INSIDE, points):
        hold = best_hold(chain, float(d), tension_n)
        units = None if hold.wrap is None else (hold.wrap.first_unit, hold.wrap.last_unit)
        out.append(LoadPoint(diameter_m=float(d), load_n=hold.load_n, load_kg=hold.load_kg, wrap_units=units))
    return tuple(out)


def predict_chain(chain: JointChain, *, tension_n: float = DEFAULT_TENSION_N,
                  diameters_m: Sequence[float] = (), cells_per_length: int = DEFAULT_CELLS_PER_LENGTH,
                  ) -> tuple[Prediction, PredictionSets]:
    """Predict a chain: its tip workspace, the graspable set at its smallest object and at each given
    diameter, its grasp range and its load curve at `tension_n`."""
    if not (math.isfinite(tension_n) and tension_n > 0):
        raise DesignError(f"cable tension must be > 0 N, got {tension_n:g}", hint="e.g. --tension-n 100")
    if cells_per_length < 10:
        raise DesignError(f"grid too coarse: {cells_per_length} cells per body length (need ≥ 10)")
    for d in diameters_m:
        if not (math.isfinite(d) and d > 0):
            raise DesignError(f"object diameter must be > 0, got {d * 1000:g} mm")
    cell = chain.length_m / cells_per_length
    tip = tip_points_m(chain, cell)
    tip = np.vstack([tip, tip * np.array([1.0, -1.0])])
    span = grasp_range(chain)
    wanted = ([span.smallest_m * _INSIDE] if span.smallest_m is not None else []) + list(diameters_m)
    graspable = {float(d): graspable_points_m(chain, float(d), cell) for d in wanted}
    objects = tuple(
        ObjectWorkspace(diameter_m=d, graspable=len(p) > 0, area_m2=area_m2(p, cell))
        for d, p in graspable.items()
    )
    curve: tuple[LoadPoint, ...] = ()
    if span.smallest_m is not None and span.largest_m is not None:
        curve = load_curve(chain, tension_n, span.smallest_m, span.largest_m)
    max_load = max((p.load_kg for p in curve), default=0.0)
    prediction = Prediction(
        design=chain.name,
        variant=chain.variant,
        tension_n=tension_n,
        mass_kg=chain.mass_kg,
        tip_workspace_area_m2=area_m2(tip, cell),
        smallest_diameter_m=span.smallest_m,
        largest_diameter_m=span.largest_m,
        range_has_gaps=span.gaps,
        objects=objects,
        load_curve=curve,
        max_load_kg=max_load,
        max_load_to_weight=max_load / chain.mass_kg if chain.mass_kg > 0 else math.inf,
        cell_m=cell,
    )
    sets = PredictionSets(tip_m=tip, envelope_m=(envelope_m(chain, 1), envelope_m(chain, -1)),
                          graspable_m=graspable)
    return prediction, sets


def predict(design: SpiralDesign, stiffness_nm_rad: Sequence[float], *, variant: Variant = "spirob",
            tension_n: float = DEFAULT_TENSION_N, diameters_m: Sequence[float] = (),
            cells_per_length: int = DEFAULT_CELLS_PER_LENGTH) -> tuple[Prediction, PredictionSets]:
    """Predict a design (see `predict_chain`); `stiffness_nm_rad` as for `chain.joint_chain`."""
    chain = joint_chain(design, stiffness_nm_rad, variant)
    return predict_chain(chain, tension_n=tension_n, diameters_m=diameters_m,
                         cells_per_length=cells_per_length)

