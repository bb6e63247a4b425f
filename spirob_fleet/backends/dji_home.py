"""A dji_can device's home across agent restarts: the motors' multi-turn positions, kept and checked.

A DJI driver reports its rotor angle within one rotor turn (0…8191); the turns are counted by the
host, and a new process starts counting afresh. So the home is persisted with each motor's last
multi-turn rotor position (spirob_fleet.cable.homing.HomeStore). When the agent comes back, each
motor's first angle is matched to the persisted position: the turn is taken as the one nearest to
it, and the home is kept only if the angle lies within `tolerance_rotor_ticks` of it (the motor did
not turn while the agent was down). Otherwise the home is stale and the device must be homed again.

What this cannot see: a motor that turned a whole number of rotor turns (± the tolerance) while
the agent was down looks unmoved (with the M2006's 36:1 gearbox a rotor turn is ~2 mm of cable on
a 12 mm spool). deploy/HARDWARE.md says when to home again regardless.
"""

from __future__ import annotations

from collections.abc import Sequence

from spirob_fleet.cable.homing import HomeCable, HomeRecord
from spirob_fleet.motors import ENCODER_TICKS

HALF_TURN = ENCODER_TICKS // 2


def nearest_turn(angle_ticks: int, last_rotor_ticks: int) -> tuple[int, int]:
    """(multi-turn position nearest to `last_rotor_ticks` with this rotor angle, how far it is from it)."""
    moved = (angle_ticks - last_rotor_ticks + HALF_TURN) % ENCODER_TICKS - HALF_TURN
    return last_rotor_ticks + moved, moved


def restored_home(record: HomeRecord | None, names: Sequence[str], moved_ticks: Sequence[int | None],
                  tolerance_ticks: int) -> tuple[list[float] | None, str | None]:
    """(raw home lengths, None) if the record still holds, else (None, why not)."""
    if record is None:
        return None, None
    recorded = [c.name for c in record.cables]
    if recorded != list(names):
        return None, f"the persisted home lists cables {recorded}, the device has {list(names)}"
    moved = [(n, m) for n, m in zip(names, moved_ticks, strict=True) if m is None or abs(m) > tolerance_ticks]
    if moved:
        detail = ", ".join(f"{n} by {m} rotor ticks" if m is not None else f"{n} (no position)"
                           for n, m in moved)
        return None, (f"its persisted home is stale: the motors turned while the agent was down ({detail}; "
                      f"tolerance {tolerance_ticks})")
    return [c.home_raw_m for c in record.cables], None


def home_cables(names: Sequence[str], homes_raw_m: Sequence[float],
                rotor_ticks: Sequence[int]) -> list[HomeCable]:
    """The records to persist for each cable."""
    return [HomeCable(name=n, home_raw_m=h, last_rotor_ticks=t)
            for n, h, t in zip(names, homes_raw_m, rotor_ticks, strict=True)]
