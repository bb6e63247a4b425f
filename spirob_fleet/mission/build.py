"""From a validated step to its Guard: the table of behaviours by step type."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from pydantic import TypeAdapter

from spirob_fleet.mission import basic, composite
from spirob_fleet.mission.behaviour import Behaviour, Guard
from spirob_fleet.mission.context import MissionError
from spirob_fleet.mission.record import StepRecord
from spirob_fleet.mission.spec import Recovery, SequenceStep, Step

STEP_ADAPTER: TypeAdapter = TypeAdapter(Step)

LeafFactory = Callable[[Any, StepRecord], Behaviour]

BASIC_LEAVES: dict[str, LeafFactory] = {
    "cables": basic.CablesBehaviour,
    "wait": basic.WaitBehaviour,
    "activate": basic.ActivateBehaviour,
    "safe": basic.SafeBehaviour,
    "move_mount": basic.MoveMountBehaviour,
    "scene": basic.SceneBehaviour,
}
"""Behaviours of the engine's own leaf steps."""


def leaves() -> dict[str, LeafFactory]:
    """The behaviour of every leaf step type: the engine's own, the drone's, the strategies'. Named
    here, one list (nothing registers itself on import); the modules are imported when first asked
    for, since they import the engine's modules."""
    from spirob_fleet.mission import drone_step
    from spirob_fleet.mission.strategies import (
        array,
        lift_check,
        octopus,
        octopus_calibrate,
        place_check,
        set_down,
        sweep,
        whip,
        whip_grasp,
    )

    return {
        **BASIC_LEAVES,
        "drone": drone_step.DroneBehaviour,
        "check_lifted": lift_check.CheckLiftedBehaviour,
        "check_placed": place_check.CheckPlacedBehaviour,
        "octopus_grasp": octopus.OctopusGraspBehaviour,
        "sweep_grasp": sweep.SweepGraspBehaviour,
        "calibrate_contact": octopus_calibrate.CalibrateContactBehaviour,
        "whip_curl": whip.WhipCurlBehaviour,
        "whip_grasp": whip_grasp.WhipGraspBehaviour,
        "set_down": set_down.SetDownBehaviour,
        "array_pick": array.ArrayPickBehaviour,
    }


def check_buildable(steps: list[Any]) -> None:
    """Raise MissionError for a step type this installation has no behaviour for."""
    known = leaves()

    def walk(step: Any) -> None:
        kind = step.type
        if kind not in known and kind not in ("sequence", "parallel", "repeat"):
            raise MissionError(f"step type {kind!r} has no behaviour here", hint="update spirob-fleet")
        for child in getattr(step, "steps", None) or []:
            walk(child)
        if isinstance(step.on_failure, Recovery):
            for child in step.on_failure.recover:
                walk(child)

    for step in steps:
        walk(step)


def build_guard(step: Any, path: str, parent: StepRecord | None = None) -> Guard:
    """The Guard (with its record appended under `parent`) that runs `step`."""
    record = StepRecord(path=path, type=step.type, name=step.label())
    if parent is not None:
        parent.children.append(record)
    recovery = None
    if isinstance(step.on_failure, Recovery):
        recovery_step = SequenceStep(name=f"recover {record.name}", steps=step.on_failure.recover)
        recovery = build_guard(recovery_step, f"{path}.recover")
        record.recovery = recovery.record
    kind = step.type
    if kind == "sequence":
        factory = lambda: composite.SequenceBehaviour(step, record, build_guard)  # noqa: E731
    elif kind == "parallel":
        factory = lambda: composite.ParallelBehaviour(step, record, build_guard)  # noqa: E731
    elif kind == "repeat":
        factory = lambda: composite.RepeatBehaviour(step, record, build_guard, STEP_ADAPTER)  # noqa: E731
    else:
        leaf = leaves()[kind]
        factory = lambda: leaf(step, record)  # noqa: E731
    return Guard(step, record, factory, recovery)
