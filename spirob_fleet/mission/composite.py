"""Behaviours that hold other steps: sequence, parallel, repeat."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from pydantic import TypeAdapter

from spirob_fleet.mission.behaviour import Behaviour, Guard, Status
from spirob_fleet.mission.context import MissionContext
from spirob_fleet.mission.record import StepRecord

GuardBuilder = Callable[[Any, str, StepRecord], Guard]
"""(step, path, parent record) → a Guard whose record is appended to the parent's children."""


class SequenceBehaviour(Behaviour):
    """Children one after another; fails when one fails (after its own on_failure)."""

    def __init__(self, step: Any, record: StepRecord, build: GuardBuilder) -> None:
        super().__init__(step, record)
        self.build = build
        self.children: list[Guard] = []
        self.index = 0

    def start(self, ctx: MissionContext) -> None:
        self.record.children.clear()
        self.children = [
            self.build(child, _join(self.record.path, i), self.record)
            for i, child in enumerate(self.step.steps)
        ]
        self.index = 0

    def update(self, ctx: MissionContext) -> Status:
        while self.index < len(self.children):
            status = self.children[self.index].tick(ctx)
            if status is Status.RUNNING:
                return status
            if status is Status.FAILURE:
                return self.fail(f"step {self.children[self.index].record.name} failed")
            self.index += 1
        return Status.SUCCESS

    def stop(self, ctx: MissionContext) -> None:
        for child in self.children:
            child.interrupt(ctx)


class ParallelBehaviour(SequenceBehaviour):
    """Children at the same time; succeeds when all succeed, fails as soon as one fails."""

    def update(self, ctx: MissionContext) -> Status:
        statuses = [child.tick(ctx) for child in self.children]
        if Status.FAILURE in statuses:
            failed = self.children[statuses.index(Status.FAILURE)].record.name
            return self.fail(f"step {failed} failed")
        return Status.SUCCESS if all(s is Status.SUCCESS for s in statuses) else Status.RUNNING


def _join(path: str, index: int) -> str:
    return f"{path}.{index}" if path else str(index)


def _substitute(value: Any, var: str, item: str) -> Any:
    if isinstance(value, str):
        return value.replace("${" + var + "}", item)
    if isinstance(value, list):
        return [_substitute(v, var, item) for v in value]
    if isinstance(value, dict):
        return {k: _substitute(v, var, item) for k, v in value.items()}
    return value


class RepeatBehaviour(Behaviour):
    """The steps `count` times, or `times_each` times per item of `over` with `${var}` replaced; with
    `until: success` only until a cycle succeeds (a failed cycle moves on to the next)."""

    def __init__(self, step: Any, record: StepRecord, build: GuardBuilder, step_adapter: TypeAdapter) -> None:
        super().__init__(step, record)
        self.build = build
        self.adapter = step_adapter
        step = self.step
        items = [str(i) for i in range(step.count)] if step.count is not None else list(step.over)
        times = 1 if step.count is not None else step.times_each
        self.plan = [(item, n) for item in items for n in range(times)]
        self.cycle = 0
        self.current: list[Guard] = []
        self.index = 0

    def start(self, ctx: MissionContext) -> None:
        self.record.children.clear()
        self.cycle = 0
        self._begin_cycle()

    def _begin_cycle(self) -> None:
        item, n = self.plan[self.cycle]
        cycle_record = StepRecord(
            path=f"{self.record.path}[{self.cycle}]", type="cycle", name=f"{item}#{n}" if n else item
        )
        cycle_record.measured["item"] = item
        self.record.children.append(cycle_record)
        self.current = []
        for i, child in enumerate(self.step.steps):
            if self.step.over is not None:
                raw = _substitute(child.model_dump(mode="json", exclude_none=True), self.step.var, item)
                child = self.adapter.validate_python(raw)
            self.current.append(self.build(child, _join(cycle_record.path, i), cycle_record))
        self.index = 0

    def update(self, ctx: MissionContext) -> Status:
        while True:
            cycle_record = self.record.children[-1]
            while self.index < len(self.current):
                status = self.current[self.index].tick(ctx)
                if status is Status.RUNNING:
                    if cycle_record.started_s is None:
                        cycle_record.started_s, cycle_record.status = ctx.now_s(), "running"
                    return status
                if status is Status.FAILURE:
                    cycle_record.status, cycle_record.ended_s = "failure", ctx.now_s()
                    if self.step.until != "success":
                        return self.fail(f"cycle {cycle_record.name} failed")
                    break  # until success: on to the next cycle
                self.index += 1
            if cycle_record.status != "failure":
                records = (r for c in cycle_record.children for r in c.walk())
                failed = any(r.status in ("failure", "timeout") for r in records)
                cycle_record.status = "failure" if failed else "success"
                cycle_record.ended_s = ctx.now_s()
            self.cycle += 1
            if self.step.until == "success" and cycle_record.status == "success":
                self._summarise()
                self.measured["succeeded_item"] = cycle_record.measured["item"]
                return self.succeed(f"cycle {cycle_record.name} succeeded "
                                    f"({len(self.record.children) - 1} failed before it)")
            if self.cycle >= len(self.plan):
                if self.step.until == "success":
                    self._summarise()
                    return self.fail(f"no cycle succeeded ({len(self.plan)} tried)")
                return self._summarise()
            self._begin_cycle()

    def _summarise(self) -> Status:
        per_item: dict[str, list[int]] = {}
        for cycle in self.record.children:
            ok = cycle.status == "success"
            stats = per_item.setdefault(cycle.measured["item"], [0, 0])
            stats[0] += ok
            stats[1] += 1
        self.measured["success_rate"] = {k: s / n for k, (s, n) in per_item.items()}
        self.measured["cycles"] = len(self.record.children)
        total = sum(s for s, _ in per_item.values())
        self.measured["overall_success_rate"] = total / max(1, len(self.record.children))
        return self.succeed(f"{total}/{len(self.record.children)} cycles succeeded")

    def stop(self, ctx: MissionContext) -> None:
        for guard in self.current:
            guard.interrupt(ctx)
