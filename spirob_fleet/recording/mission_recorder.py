"""MissionRecorder: the mission engine's steps (text log and timeline), measured values and scene."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from spirob_fleet.recording import paths
from spirob_fleet.recording.errors import RecordingError
from spirob_fleet.recording.stream import ProcessRecorder, to_json

SHAPES = ("box", "sphere", "cylinder")
"""Scene object shapes; size_m is (x, y, z) for a box, (d,) for a sphere, (d, length) for a cylinder."""


class MissionRecorder(ProcessRecorder):
    """Records one mission run: each step's start and finish with outcome, measured values and the scene."""

    def __init__(self, run_dir: Path, recording_id: str, mission: str, *, process: str = "mission") -> None:
        super().__init__(run_dir, recording_id, process)
        self.mission = mission
        self._steps: list[str] = []
        self._running: dict[str, float] = {}
        self._log_static(paths.MISSION_LOG, rr.AnyValues(mission=mission))

    def text(self, message: str, wall_s: float, level: str = "INFO") -> None:
        """A line in the mission's text log."""
        if level not in ("TRACE", "DEBUG", "INFO", "WARN", "ERROR", "CRITICAL"):
            raise RecordingError(f"unknown log level {level!r}")
        self._log(paths.MISSION_LOG, wall_s, None, rr.TextLog(message, level=level))

    def step_started(self, step: str, kind: str, wall_s: float, devices: Sequence[str] = (),
                     params: dict[str, Any] | None = None) -> None:
        """A step begins (kind: grasp, whip, curl, array_pick, drone…; devices it drives)."""
        entity = paths.mission_step(step)
        if step in self._running:
            raise RecordingError(f"step {step!r} is already running", hint="finish it first")
        if step not in self._steps:
            self._steps.append(step)
        self._running[step] = wall_s
        self._log(entity, wall_s, None, rr.TextLog(f"{step} ({kind}) started", level="INFO"),
                  rr.AnyValues(event="started", step=step, step_kind=kind,
                               devices_json=json.dumps(list(devices)), data_json=to_json(params)))
        self._log(paths.MISSION_STEP_INDEX, wall_s, None, rr.Scalars(float(self._steps.index(step))))

    def step_finished(self, step: str, outcome: str, wall_s: float,
                      measured: dict[str, float] | None = None, message: str = "") -> None:
        """A step ends with an outcome (success, failure, aborted, timeout…) and what it measured."""
        if step not in self._running:
            raise RecordingError(f"step {step!r} was not started", hint="call step_started first")
        started = self._running.pop(step)
        measured = dict(measured or {})
        for name, value in measured.items():
            self.measure(step, name, float(value), wall_s)
        level = "INFO" if outcome == "success" else "WARN"
        text = f"{step} finished: {outcome} after {wall_s - started:.3f} s"
        text += f" — {message}" if message else ""
        self._log(paths.mission_step(step), wall_s, None, rr.TextLog(text, level=level),
                  rr.AnyValues(event="finished", step=step, outcome=outcome, message=message,
                               duration_s=wall_s - started, measured_json=to_json(measured)))
        self._log(paths.MISSION_STEP_INDEX, wall_s, None, rr.Scalars(-1.0))

    def measure(self, step: str, name: str, value: float, wall_s: float) -> None:
        """A value a step measured (e.g. peak_tension_n, grasp_width_m) as a scalar series."""
        self._log(paths.step_measured(step, name), wall_s, None, rr.Scalars(float(value)))

    def scene_object(self, name: str, shape: str, size_m: Sequence[float], position_m: Sequence[float],
                     quat_xyzw: Sequence[float] = (0.0, 0.0, 0.0, 1.0),
                     color: Sequence[int] = (200, 160, 60)) -> None:
        """An object of the scene as a static shape (box, sphere or cylinder along z)."""
        size = np.asarray(size_m, np.float64)
        pos = np.asarray(position_m, np.float64).reshape(1, 3)
        q = [list(quat_xyzw)]
        if shape == "box" and size.shape == (3,):
            arch = rr.Boxes3D(centers=pos, half_sizes=[size / 2], quaternions=q, colors=[color],
                              labels=[name])
        elif shape == "sphere" and size.shape == (1,):
            arch = rr.Ellipsoids3D(centers=pos, half_sizes=[[size[0] / 2] * 3], colors=[color], labels=[name])
        elif shape == "cylinder" and size.shape == (2,):
            # Capsules3D starts at translation and runs along +z: shift by half the length.
            arch = rr.Capsules3D(lengths=[size[1]], radii=[size[0] / 2], colors=[color], labels=[name],
                                 translations=pos - [0.0, 0.0, size[1] / 2], quaternions=q)
        else:
            raise RecordingError(f"scene object {name!r}: shape {shape!r} with size {list(size)} is invalid",
                                 hint="box: (x, y, z); sphere: (diameter,); cylinder: (diameter, length)")
        self._log_static(paths.scene_object(name), arch)
