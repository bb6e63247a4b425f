"""A run written with the real recorders, with known contents, for the recording tests."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from spirob_fleet.cable.models import (
    CableInfo,
    CableLimits,
    CableMode,
    CableReading,
    GroupInfo,
    GroupState,
    Lifecycle,
)
from spirob_fleet.recording.recorder import DeviceRecorder, DroneRecorder, MissionRecorder
from spirob_fleet.recording.runs import Run

RATE_HZ = 1000.0
DURATION_S = 2.0
DEVICE_CLOCK_OFFSET_S = 100.0


def arm_info(device: str = "arm2") -> GroupInfo:
    """A 2-cable arm that reports motor temperature."""
    return GroupInfo(device=device, kind="spirob_2cable", reports_temperature=True,
                     cables=(CableInfo(name="left", limits=CableLimits()),
                             CableInfo(name="right", limits=CableLimits())))


def tension_left_n(t_s: float) -> float:
    """The left cable's tension in the written run: peaks at 5 N at t = pi/6 s."""
    return 3.0 + 2.0 * math.sin(3.0 * t_s)


def arm_state(t_s: float, lifecycle: Lifecycle = Lifecycle.ACTIVE, fault: str | None = None) -> GroupState:
    """The arm's state at run time t_s (device clock = t_s + 100 s)."""
    return GroupState(
        stamp_s=t_s + DEVICE_CLOCK_OFFSET_S, lifecycle=lifecycle, fault=fault,
        modes=(CableMode.FORCE, CableMode.RELAXED), setpoints=(3.0, 0.0),
        cables=(CableReading(0.1 + 0.01 * t_s, 0.01, tension_left_n(t_s), 0.5, 30.0 + t_s),
                CableReading(0.1, 0.0, 0.2, 0.0, 31.0)),
    )


@dataclass
class WrittenRun:
    """A run written by `write_run`, with the values the tests expect back."""

    run: Run
    start_wall_s: float
    samples: int


def write_run(runs_dir: Path, start_wall_s: float = 1.8e9, outcome: str = "failure",
              device: str = "arm2", mission: str = "octopus_grasp") -> WrittenRun:
    """A 2 s run at 1 kHz: one arm agent, the mission engine and a drone, each in its own file."""
    run = Run.create(runs_dir, wall_s=start_wall_s, mission=mission, devices=(device,))
    rid = run.manifest.recording_id
    n = int(DURATION_S * RATE_HZ)
    with MissionRecorder(run.dir, rid, mission) as m, \
            DeviceRecorder(run.dir, rid, arm_info(device)) as d, \
            DroneRecorder(run.dir, rid, "hexa") as dr:
        m.scene_object("ball", "sphere", (0.08,), (0.3, 0.0, 0.1))
        m.scene_object("table", "box", (1.0, 1.0, 0.05), (0.0, 0.0, -0.025))
        m.step_started("approach", "drone", start_wall_s, devices=("hexa",))
        dr.status("GUIDED", True, start_wall_s)
        for i in range(n):
            t = i / RATE_HZ
            w = start_wall_s + t
            lifecycle = Lifecycle.CONFIGURED if i < 10 else Lifecycle.ACTIVE
            fault = None
            if i >= 1900:
                lifecycle, fault = Lifecycle.FAULT, "motor left over temperature"
            d.state(arm_state(t, lifecycle, fault), w)
            if i % 20 == 0:
                dr.pose((0.0, 0.0, t), (0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)), w)
                pts = np.c_[np.linspace(0, 0.3, 12), np.zeros(12), np.linspace(0, 0.1 * t, 12)]
                d.body(pts, w)
            if i == 500:
                d.event("contact", "left cable tension jump", w, {"cable": "left", "tension_n": 4.99})
                m.step_finished("approach", "success", w, {"height_m": 0.5})
                m.step_started("grasp", "grasp", w, devices=(device,))
            if i == 800:
                d.event("limit", "left cable at max length", w, {"cable": "left"}, level="WARN")
        m.step_finished("grasp", "failure", start_wall_s + 1.95, {"peak_tension_n": 5.0}, message="slipped")
        dr.status("LAND", False, start_wall_s + 1.99)
    run.finish(outcome, start_wall_s + DURATION_S)
    return WrittenRun(run=run, start_wall_s=start_wall_s, samples=n)
