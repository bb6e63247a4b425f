"""The backends the cable contract suite runs against, each as a factory of a `Rig`.

A factory is a context manager that builds one device (with whatever emulator it needs), yields a
`Rig` and tears everything down. Add a backend by adding a factory to `FACTORIES`.
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass
from pathlib import Path

from spirob_fleet.backends import dji_can, ideal, pen_serial, sim
from spirob_fleet.backends.motor_emulator import CableLoad, MotorEmulator
from spirob_fleet.backends.pen_emulator import PenEmulator
from spirob_fleet.cable import CableGroup, GroupState
from spirob_fleet.device_config import DeviceConfig, load_device_file


@dataclass
class Rig:
    """A backend under test, with the handles the contract needs."""

    group: CableGroup
    step: Callable[[float], GroupState]
    """Let `dt_s` pass on the device's clock (polling meanwhile) and return the latest state."""
    induce_fault: Callable[[], None] | None = None
    """Make the device fail the way it can (a motor unplugged, a stream stopped); None if it cannot."""
    clear_fault: Callable[[], None] | None = None
    """Remove the cause of the induced fault."""
    move_by_hand: Callable[[Sequence[float]], None] | None = None
    """Read-only devices: move the cables by hand by these displacements (m) from where they started."""
    position_tolerance_m: float = 0.001
    """How close position mode must come to its setpoint (the contract's stated tolerance)."""
    speed_tolerance_rel: float = 0.3
    """How close speed mode must come to its setpoint, relative (the contract's stated tolerance)."""
    elastic_load: bool = True
    """The cables pull back when relaxed (an arm's elastic layer); False for an ideal backend."""
    known_gaps: dict[str, str] | None = None
    """Contract tests this backend is known to fail, by test name, with why (run as xfail)."""


Factory = Callable[[], AbstractContextManager[Rig]]


def realtime_step(group: CableGroup, poll_every_s: float = 0.005) -> Callable[[float], GroupState]:
    """`Rig.step` for a backend that runs on the wall clock (hardware and its emulators)."""

    def step(dt_s: float) -> GroupState:
        end = time.monotonic() + dt_s
        state = group.poll(time.monotonic())
        while time.monotonic() < end:
            time.sleep(min(poll_every_s, max(0.0, end - time.monotonic())))
            state = group.poll(time.monotonic())
        return state

    return step


def _dji_config(kind: str, channel: str, timeout_s: float) -> DeviceConfig:
    limits = {"min_length_m": -0.1, "max_length_m": 0.1, "max_speed_m_s": 0.2, "max_tension_n": 60.0}
    return DeviceConfig.model_validate({
        "name": f"arm_{kind.lower()}", "kind": "cable_group", "design": "fig3_planar", "backend": "dji_can",
        "backends": {"dji_can": {"interface": "virtual", "channel": channel,
                                 "feedback_timeout_s": timeout_s}},
        "homing": {"method": "operator"},
        "cables": [
            {"name": "left", "motor": kind, "bus_id": 1, "spool_radius_m": 0.015, "limits": limits},
            {"name": "right", "motor": kind, "bus_id": 2, "spool_radius_m": 0.015, "direction": -1,
             "limits": limits},
        ],
    })


@contextmanager
def dji_rig(kind: str, timeout_s: float = 0.5, seed: int = 7) -> Iterator[Rig]:
    """`dji_can` on python-can's virtual bus against our motor emulator (2 cables, elastic load).

    The contract uses a 0.5 s silence timeout: a loaded 2-core machine can stall this whole process
    (emulator included) for a few hundred ms. tests/backends checks the 50 ms default.
    """
    channel = f"contract-{uuid.uuid4().hex}"
    loads = {(kind, 1): CableLoad(direction=1), (kind, 2): CableLoad(direction=-1)}
    emulator = MotorEmulator(channel, [(kind, 1), (kind, 2)], loads=loads, seed=seed)
    try:
        group = dji_can.create(_dji_config(kind, channel, timeout_s))
        group.home(confirm_straight=True)  # the emulated arm starts straight
        try:
            yield Rig(
                group=group,
                step=realtime_step(group),
                induce_fault=lambda: emulator.set_silent((kind, 2), True),
                clear_fault=lambda: emulator.set_silent((kind, 2), False),
                position_tolerance_m=0.001,
            )
        finally:
            group.close()
    finally:
        emulator.close()


@contextmanager
def dji_gm6020() -> Iterator[Rig]:
    """Two GM6020 (direct drive) on one bus."""
    with dji_rig("GM6020") as rig:
        yield rig


@contextmanager
def dji_m2006() -> Iterator[Rig]:
    """Two M2006 through C610 drivers (36:1) on one bus."""
    with dji_rig("M2006") as rig:
        yield rig


PEN_M_PER_MM = 0.001


@contextmanager
def pen() -> Iterator[Rig]:
    """`pen_serial` reading our pen emulator through a pseudo-terminal."""
    emulator = PenEmulator(n_sliders=2, jitter_mm=0.0, seed=3)
    try:
        config = DeviceConfig.model_validate({
            "name": "micro_gripper", "kind": "cable_group", "design": "micro", "backend": "pen_serial",
            "read_only": True,
            "backends": {"pen_serial": {"port": emulator.port, "m_per_mm": PEN_M_PER_MM, "timeout_s": 0.5}},
            "cables": [{"name": "left"}, {"name": "right"}],
        })
        group = pen_serial.create(config)
        try:
            yield Rig(
                group=group,
                step=realtime_step(group),
                induce_fault=lambda: emulator.set_silent(True),
                clear_fault=lambda: emulator.set_silent(False),
                move_by_hand=lambda d_m: emulator.set_sliders([d / PEN_M_PER_MM for d in d_m]),
                position_tolerance_m=0.00002,
            )
        finally:
            group.close()
    finally:
        emulator.close()


HARDWARE_FACTORIES: dict[str, Factory] = {
    "dji_can-GM6020": dji_gm6020,
    "dji_can-M2006": dji_m2006,
    "pen_serial": pen,
}

DEVICES = Path(__file__).resolve().parents[2] / "devices"


def simulated_step(group: CableGroup, tick_s: float = 0.001) -> Callable[[float], GroupState]:
    """`Rig.step` for a backend on its own simulated clock: poll it in `tick_s` steps."""
    clock = {"now_s": 0.0}

    def step(dt_s: float) -> GroupState:
        end = clock["now_s"] + dt_s
        state = group.poll(clock["now_s"])
        while clock["now_s"] < end - 1e-12:
            clock["now_s"] = min(end, clock["now_s"] + tick_s)
            state = group.poll(clock["now_s"])
        return state

    return step


@contextmanager
def ideal_planar() -> Iterator[Rig]:
    """The `ideal` backend (first-order cables, spring tension) on the planar arm's device file."""
    config = load_device_file(DEVICES / "planar_arm.yaml").model_copy(update={"backend": "ideal"})
    group = ideal.create(config)
    try:
        yield Rig(group=group, step=simulated_step(group), elastic_load=True, position_tolerance_m=0.001)
    finally:
        group.close()


@contextmanager
def sim_planar() -> Iterator[Rig]:
    """The MuJoCo `sim` backend on the planar arm's device file (the embedded default)."""
    config = load_device_file(DEVICES / "planar_arm.yaml").model_copy(update={"backend": "sim"})
    group = sim.create(config)
    try:
        yield Rig(group=group, step=simulated_step(group), elastic_load=True, position_tolerance_m=0.001)
    finally:
        group.close()


SIMULATED_FACTORIES: dict[str, Factory] = {"ideal": ideal_planar, "sim": sim_planar}

FACTORIES: dict[str, Factory] = {**HARDWARE_FACTORIES, **SIMULATED_FACTORIES}
