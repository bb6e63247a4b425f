"""The SpiRob design model: spiral equations (1)–(9), units, presets and CAD export."""

from spirob_fleet.design.model import SpiralDesign
from spirob_fleet.design.presets import PRESETS, preset
from spirob_fleet.design.spec import DesignSpec
from spirob_fleet.design.units import Unit

__all__ = ["PRESETS", "DesignSpec", "SpiralDesign", "Unit", "preset"]
