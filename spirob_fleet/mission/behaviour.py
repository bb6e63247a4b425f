"""Behaviours: how a step runs (after py_trees: start the work, check it each tick, clean up).

A behaviour's `start` issues commands, `update` returns RUNNING / SUCCESS / FAILURE and may fill
`measured` and `message`, `stop` cleans up whether it finished or was interrupted. `Guard` wraps
one step's behaviour with the step's timeout, retries and on_failure, and keeps its record.
"""

from __future__ import annotations

from collections.abc import Callable
from enum import StrEnum
from typing import TYPE_CHECKING, Any

from spirob_fleet.errors import SpirobError
from spirob_fleet.mission.record import StepRecord
from spirob_fleet.mission.spec import STEP_DEVICE_FIELDS

if TYPE_CHECKING:
    from spirob_fleet.mission.context import MissionContext


class Status(StrEnum):
    """What a tick of a behaviour returns."""

    RUNNING = "running"
    SUCCESS = "success"
    FAILURE = "failure"


class Behaviour:
    """Base of every step's behaviour."""

    def __init__(self, step: Any, record: StepRecord) -> None:
        self.step = step
        self.record = record
        self.measured = record.measured
        self.message = ""
        self.started_s = 0.0

    def start(self, ctx: MissionContext) -> None:
        """Begin the work (send commands)."""

    def update(self, ctx: MissionContext) -> Status:
        """Check the work; return its status."""
        return Status.SUCCESS

    def stop(self, ctx: MissionContext) -> None:
        """Clean up (finished, failed, timed out or aborted)."""

    def elapsed_s(self, ctx: MissionContext) -> float:
        """Mission time since this behaviour started (paused time excluded)."""
        return ctx.now_s() - self.started_s

    def fail(self, message: str, **measured: Any) -> Status:
        """Record why it failed and return FAILURE."""
        self.message = message
        self.measured.update(measured)
        return Status.FAILURE

    def succeed(self, message: str = "", **measured: Any) -> Status:
        """Record the outcome and return SUCCESS."""
        self.message = message
        self.measured.update(measured)
        return Status.SUCCESS


def stopped_device(ctx: MissionContext, step: Any) -> str | None:
    """Why a step cannot go on because a device it drives stopped under it (its agent made it safe and
    inactive: watchdog, e-stop; or it faulted), or None. Without this check the step would wait out its
    timeout for telemetry of a device that no longer moves."""
    for field in STEP_DEVICE_FIELDS:
        device = getattr(step, field, None)
        if not isinstance(device, str) or device not in ctx.driven or device in ctx.drones:
            continue
        state = ctx.fleet.state(device)
        lifecycle = getattr(getattr(state, "lifecycle", None), "value", None)
        if lifecycle in ("inactive", "fault"):
            fault = getattr(state, "fault", None)
            return (f"{device} stopped under the step: it is {lifecycle}{f' ({fault})' if fault else ''} "
                    f"(made safe by its agent: watchdog, e-stop or a fault; see its events)")
    return None


class Guard:
    """One step: its behaviour (fresh for each attempt), timeout, retries and on_failure."""

    def __init__(
        self, step: Any, record: StepRecord, factory: Callable[[], Behaviour], recovery: Guard | None = None
    ) -> None:
        self.step = step
        self.record = record
        self.factory = factory
        self.recovery = recovery
        self.inner: Behaviour | None = None
        self.attempt_started_s = 0.0
        self.recovering = False
        self.done: Status | None = None

    def tick(self, ctx: MissionContext) -> Status:
        """Advance the step by one tick."""
        if self.done is not None:
            return self.done
        if self.recovering:
            return self._tick_recovery(ctx)
        try:
            if self.inner is None:
                self._begin_attempt(ctx)
            assert self.inner is not None
            timeout = self.step.timeout_s
            if timeout is not None and ctx.now_s() - self.attempt_started_s > timeout:
                self.inner.message = f"timed out after {timeout:g} s"
                return self._attempt_failed(ctx, timed_out=True)
            stopped = stopped_device(ctx, self.step)
            if stopped is not None:
                self.inner.message = stopped
                return self._attempt_failed(ctx)
            status = self.inner.update(ctx)
        except SpirobError as exc:
            if self.inner is None:
                self.inner = Behaviour(self.step, self.record)
            self.inner.message = exc.message
            self.record.measured["error"] = type(exc).__name__
            code = getattr(exc, "code", None)
            if code:
                self.record.measured["error_code"] = code
            return self._attempt_failed(ctx)
        if status is Status.SUCCESS:
            self._end_inner(ctx)
            return self._finish(ctx, Status.SUCCESS, "success")
        if status is Status.FAILURE:
            return self._attempt_failed(ctx)
        return Status.RUNNING

    def interrupt(self, ctx: MissionContext, status: str = "aborted") -> None:
        """Stop the step where it is (mission abort, a sibling failed in a parallel)."""
        if self.done is not None:
            return
        if self.recovering and self.recovery is not None:
            self.recovery.interrupt(ctx, status)
        if self.inner is not None:
            self._end_inner(ctx)
        if self.record.status in ("running", "pending"):
            self.record.status = status
            self.record.ended_s = ctx.now_s() if self.record.started_s is not None else None
        self.done = Status.FAILURE

    # --- internals -----------------------------------------------------------------------------
    def _begin_attempt(self, ctx: MissionContext) -> None:
        self.inner = self.factory()
        self.record.attempts += 1
        now = ctx.now_s()
        if self.record.started_s is None:
            self.record.started_s = now
            self.record.status = "running"
            ctx.step_started(self.record)
        self.attempt_started_s = now
        self.inner.started_s = now
        self.inner.start(ctx)

    def _end_inner(self, ctx: MissionContext) -> None:
        inner, self.inner = self.inner, None
        if inner is None:
            return
        self.record.message = inner.message or self.record.message
        try:
            inner.stop(ctx)
        except SpirobError as exc:
            self.record.message += f" (cleanup: {exc.message})"

    def _attempt_failed(self, ctx: MissionContext, timed_out: bool = False) -> Status:
        self._end_inner(ctx)
        if self.record.attempts <= self.step.retries:
            ctx.progress(
                f"{self.record.path} {self.record.name}: attempt {self.record.attempts} failed "
                f"({self.record.message}); retrying"
            )
            return Status.RUNNING
        outcome = "timeout" if timed_out else "failure"
        if self.recovery is not None:
            self.recovering = True
            self.record.measured["failed_as"] = outcome
            return Status.RUNNING
        return self._apply_on_failure(ctx, outcome)

    def _tick_recovery(self, ctx: MissionContext) -> Status:
        assert self.recovery is not None
        status = self.recovery.tick(ctx)
        if status is Status.RUNNING:
            return status
        self.record.measured["recovered"] = status is Status.SUCCESS
        return self._apply_on_failure(ctx, self.record.measured.get("failed_as", "failure"))

    def _apply_on_failure(self, ctx: MissionContext, outcome: str) -> Status:
        policy = self.step.on_failure
        then = policy if isinstance(policy, str) else policy.then
        if then == "skip":
            self.record.measured["skipped"] = True
            return self._finish(ctx, Status.SUCCESS, outcome)
        return self._finish(ctx, Status.FAILURE, outcome)

    def _finish(self, ctx: MissionContext, status: Status, record_status: str) -> Status:
        self.record.status = record_status
        self.record.ended_s = ctx.now_s()
        self.done = status
        ctx.step_finished(self.record)
        return status
