"""The F1⁰ rule read from the graspable-area map (Figure 3C), where the paper's linear rule cannot fit.

`benchmarks/graspable_area.py` tries F1⁰ = 5, 10, … 30 N at every point of a grid over the planar arm's
workspace, for 25, 50 and 100 mm cylinders, and records which F1⁰ grasped. On the committed map
(benchmarks/results/graspable_area.json: the arm resting on its table, the contact calibrated at each
F1⁰ of the sweep), 174 of 239 tried points grasp: the vote below picks 15 N over most of the middle (88
points), 25–30 N towards the base and along the upper edge (80; 66 points grasp only at 20 N or more,
the area the 5–15 N sweep of ec3ff19 did not have: 300 / 325 / 250 cm² against 206 / 200 / 162), and
5–10 N at the far edge (6), where at 15 N the object slips out of the wrap (the reaching cable ends as
curled as an empty grasp). That is the paper's intuition for its linear rule — a larger F1⁰ the nearer
and the higher the object — but not a plane: the map's own vote covers it. Near the edges a point's
neighbours grasp at different F1⁰, so `choices_f1_n` also gives the runners-up, which octopus_grasp
tries after a miss. (Maps made with a calibration whose runs fell between the sweep's F1⁰ had bands
grasped only after a touch in thin air: the no-contact current jumps at a pull that differs from one F1⁰
to the next, and the interpolated threshold missed it — d8a84a2's near-base 5 N band, and 20 N near the
base on a first 5–30 N map, 12 of 15 of its random reaches there.)

`MapRule` gives, for an object of a given size at (p, α), the F1⁰ the mapped points around it
vote for: at every point of the nearest mapped size (in log size), each F1⁰ tried there scores
+w if it grasped and −w if it missed, w = exp(−(d/SIGMA_M)²), d the distance in the table plane;
the highest score wins. An F1⁰ not tried at a point says nothing there: the map's refined boundary
points try the strategy's own F1⁰ first and the rest only if it missed (graspable_area.py), so a
point grasped at 15 N alone may well grasp at 5 N too. (Counting only grasps, untried as missed,
chose 15 N for 6 of the 12 misses at the far edge of the first fresh seed's 200 draws.) The
real robot has what this needs: the object's approximate position and size (a camera's), and a map
made once on the device (`graspable_area.py --save-calibration`), stored in its calibration as
`f1_map`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from spirob_fleet.errors import ConfigError

REMAKE_HINT = "remake it: python benchmarks/graspable_area.py --save-calibration DIR"
SIGMA_M = 0.025
"""The vote's reach: the map's grid is 5 cm, refined to 2.5 cm along the boundary."""
CALIBRATION_KEY = "f1_map"


class BadF1Map(ConfigError):
    """A device calibration's `f1_map` that cannot be read."""


@dataclass(frozen=True, slots=True)
class MapPoint:
    """One tried point of the map: the object's size and place, each F1⁰ that grasped and each tried."""

    size_m: float
    x_m: float
    y_m: float
    f1_n: tuple[float, ...]
    """The F1⁰ that grasped here."""
    tried_f1_n: tuple[float, ...] = ()
    """Every F1⁰ tried here (grasped or missed); those of f1_n when not given."""

    def vote(self, f1_n: float) -> int:
        """+1: grasped at f1_n; −1: tried at f1_n and missed; 0: not tried."""
        if f1_n in self.f1_n:
            return 1
        return -1 if f1_n in self.tried_f1_n else 0


@dataclass(frozen=True, slots=True)
class MapRule:
    """F1⁰ by a vote of the mapped points around the object (see the module's docstring)."""

    points: tuple[MapPoint, ...]
    source: str

    @property
    def sizes_m(self) -> tuple[float, ...]:
        return tuple(sorted({q.size_m for q in self.points}))

    def nearest_size_m(self, size_m: float | None) -> float:
        """The mapped size closest to `size_m` in log scale (the middle one when the size is unknown)."""
        sizes = self.sizes_m
        if size_m is None or size_m <= 0:
            return sizes[len(sizes) // 2]
        return min(sizes, key=lambda s: abs(math.log(s / size_m)))

    def scores(self, x_m: float, y_m: float, size_m: float | None) -> dict[float, float]:
        """Each swept F1⁰'s vote at (x, y) for an object of `size_m`."""
        size = self.nearest_size_m(size_m)
        votes: dict[float, float] = {}
        for q in self.points:
            if q.size_m != size:
                continue
            w = math.exp(-((math.hypot(q.x_m - x_m, q.y_m - y_m) / SIGMA_M) ** 2))
            for f in set(q.f1_n) | set(q.tried_f1_n):
                votes[f] = votes.get(f, 0.0) + w * q.vote(f)
        return votes

    def f1_values_n(self) -> tuple[float, ...]:
        """Every F1⁰ the rule can choose (every F1⁰ the map tried), lowest first."""
        return tuple(sorted({f for q in self.points for f in (*q.f1_n, *q.tried_f1_n)}))

    def f1_range_n(self) -> tuple[float, float]:
        """The lowest and highest F1⁰ the rule can choose."""
        values = self.f1_values_n()
        return values[0], values[-1]

    def f1_n(self, p_m: float, alpha_rad: float, size_m: float | None = None) -> float:
        """The F1⁰ with the highest vote at (p, α); ties go to the higher F1⁰ (the arm stays tighter)."""
        return self.choices_f1_n(p_m, alpha_rad, size_m)[0]

    def choices_f1_n(self, p_m: float, alpha_rad: float, size_m: float | None = None) -> tuple[float, ...]:
        """The F1⁰ to try at (p, α), in order: the best vote first (ties: the higher F1⁰), then every
        other F1⁰ the map says grasped around here (a positive vote), best first. A grasp the cables say
        missed tries the next one."""
        votes = self.scores(p_m * math.cos(alpha_rad), p_m * math.sin(alpha_rad), size_m)
        ranked = sorted(votes, key=lambda f: (round(votes[f], 9), f), reverse=True)
        return (ranked[0], *(f for f in ranked[1:] if votes[f] > 0))

    def to_calibration(self) -> dict[str, Any]:
        """The calibration-store form."""
        return {
            "source": self.source,
            "points": [[q.size_m, q.x_m, q.y_m, list(q.f1_n), list(q.tried_f1_n)] for q in self.points],
        }

    @classmethod
    def from_calibration(cls, data: Any) -> MapRule:
        """From the calibration-store form; BadF1Map when it is not one."""
        try:
            points = tuple(_point(*row) for row in data["points"])
            source = str(data.get("source", "calibration"))
        except (KeyError, TypeError, ValueError) as exc:
            raise BadF1Map(f"the calibration's {CALIBRATION_KEY!r} is not a map: {exc!r}",
                           hint=REMAKE_HINT) from exc
        if not any(q.f1_n for q in points):
            raise BadF1Map(f"the calibration's {CALIBRATION_KEY!r} has no grasped point", hint=REMAKE_HINT)
        return cls(points, source)

    @classmethod
    def from_area_points(cls, points: Sequence[dict[str, Any]], source: str) -> MapRule:
        """From graspable_area.py's JSON `points`: each one tried (grasped or missed) with its trials."""
        tried = [
            MapPoint(float(p["size_m"]), float(p["x_m"]), float(p["y_m"]),
                     tuple(float(t["f1_n"]) for t in p["trials"] if t["success"]),
                     tuple(float(t["f1_n"]) for t in p["trials"]))
            for p in points
            if p.get("trials")
        ]
        if not any(q.f1_n for q in tried):
            raise BadF1Map(f"{source}: no grasped point in the map")
        return cls(tuple(tried), source)


def _point(size_m: Any, x_m: Any, y_m: Any, f1_n: Any, tried_f1_n: Any = None) -> MapPoint:
    grasped = tuple(float(f) for f in f1_n)
    tried = grasped if tried_f1_n is None else tuple(float(f) for f in tried_f1_n)
    return MapPoint(float(size_m), float(x_m), float(y_m), grasped, tried)
