"""MuJoCo simulation of SpiRobs: arm models from a design, motor models, scenes, objects and the World."""

from spirob_fleet.sim.options import SimOptions, parse_options
from spirob_fleet.sim.world import MOTOR_TICK_S, SceneParts, World

__all__ = ["MOTOR_TICK_S", "SceneParts", "SimOptions", "World", "parse_options"]
