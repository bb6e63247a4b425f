"""Quantities with units in mission files: `0.02`, `"2 cm/s"` and `"20 mm/s"` are the same speed.

A field's name carries its SI unit (`speed_m_s`); a plain number is in that unit, a string names its
own unit, which must be of the field's dimension.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any

from pydantic import BeforeValidator, WithJsonSchema

_UNITS: dict[str, dict[str, float]] = {
    "m": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6},
    "s": {"s": 1.0, "ms": 1e-3, "min": 60.0},
    "m/s": {"m/s": 1.0, "cm/s": 1e-2, "mm/s": 1e-3},
    "N": {"N": 1.0, "kN": 1e3, "mN": 1e-3},
    "A": {"A": 1.0, "mA": 1e-3},
    "rad": {"rad": 1.0, "deg": math.pi / 180.0, "°": math.pi / 180.0},
    "kg": {"kg": 1.0, "g": 1e-3},
    "Hz": {"Hz": 1.0, "kHz": 1e3},
    "N/s": {"N/s": 1.0},
}
_NUMBER_UNIT = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([^\d\s].*?)?\s*$")


def parse_quantity(value: Any, unit: str) -> float:
    """A number in `unit`, or a string 'number unit' converted to `unit`; ValueError says what's expected."""
    table = _UNITS[unit]
    if isinstance(value, bool):
        raise ValueError(f"expected a quantity in {unit}, got {value!r}")
    if isinstance(value, int | float):
        number = float(value)
    elif isinstance(value, str):
        match = _NUMBER_UNIT.match(value)
        if not match:
            raise ValueError(f"expected a quantity in {unit} such as 0.5 or '0.5 {unit}', got {value!r}")
        given = match.group(2) or unit
        if given not in table:
            raise ValueError(
                f"unit {given!r} is not a unit of {unit} (use one of: {', '.join(table)}), got {value!r}"
            )
        number = float(match.group(1)) * table[given]
    else:
        raise ValueError(f"expected a quantity in {unit}, got {value!r}")
    if not math.isfinite(number):
        raise ValueError(f"expected a finite quantity in {unit}, got {value!r}")
    return number


def _quantity(unit: str) -> Any:
    examples = ", ".join(list(_UNITS[unit])[:3])
    return Annotated[
        float,
        BeforeValidator(lambda v: parse_quantity(v, unit)),
        WithJsonSchema(
            {
                "anyOf": [
                    {"type": "number"},
                    {"type": "string", "pattern": r"^\s*[-+]?[0-9.eE+-]+\s*\S*\s*$"},
                ],
                "description": f"in {unit}, or a string with a unit ({examples})",
            }
        ),
    ]


Length = _quantity("m")
Duration = _quantity("s")
Speed = _quantity("m/s")
Force = _quantity("N")
Current = _quantity("A")
Angle = _quantity("rad")
Mass = _quantity("kg")
Frequency = _quantity("Hz")
ForceRate = _quantity("N/s")
