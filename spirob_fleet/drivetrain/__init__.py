"""Motor ↔ cable: one transmission model and one control loop for the sim, the emulator and the motors."""

from spirob_fleet.drivetrain.loop import CableLoop, LoopGains
from spirob_fleet.drivetrain.transmission import Transmission

__all__ = ["CableLoop", "LoopGains", "Transmission"]
