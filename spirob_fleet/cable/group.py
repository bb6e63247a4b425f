"""The `CableGroup` protocol every backend implements, and a base class that does the common part.

A backend is driven by one owner (its agent). The owner calls `poll(now_s)` in its loop: the
backend advances to that time (a simulation steps its physics, a hardware backend drains its bus
and runs its loops) and returns the latest `GroupState`. Commands are validated here — lifecycle,
read-only, limits — before the backend's `_apply` sees them, so every backend refuses the same
things with the same errors.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

from spirob_fleet.cable.models import (
    CableCommand,
    CableMode,
    CableReading,
    GroupInfo,
    GroupState,
    Lifecycle,
    SafeAction,
)
from spirob_fleet.errors import DeviceFault, LifecycleError, ReadOnlyDevice, SetpointOutOfRange


@runtime_checkable
class CableGroup(Protocol):
    """One actuator group (a device's cables) in cable units."""

    @property
    def info(self) -> GroupInfo: ...

    @property
    def lifecycle(self) -> Lifecycle: ...

    def activate(self) -> None: ...

    def deactivate(self) -> None: ...

    def reset_fault(self) -> None: ...

    def command(self, commands: Sequence[CableCommand]) -> None: ...

    def make_safe(self, action: SafeAction | None = None) -> None: ...

    def poll(self, now_s: float) -> GroupState: ...

    def close(self) -> None: ...


class CableGroupBase:
    """Lifecycle, validation and bookkeeping shared by every backend.

    Subclasses implement `_apply(index, mode, setpoint)`, `_advance(now_s)`, `_read()` and may
    override `_on_activate`, `_on_close`. They call `_fail(reason)` when the hardware fails.
    """

    def __init__(self, info: GroupInfo) -> None:
        self._info = info
        self._lifecycle = Lifecycle.CONFIGURED
        n = len(info.cables)
        self._modes: list[CableMode] = [CableMode.RELAXED] * n
        self._setpoints: list[float] = [0.0] * n
        self._fault: str | None = None
        self._now_s = 0.0

    # --- the protocol -------------------------------------------------------------------------
    @property
    def info(self) -> GroupInfo:
        return self._info

    @property
    def lifecycle(self) -> Lifecycle:
        return self._lifecycle

    @property
    def fault(self) -> str | None:
        return self._fault

    def activate(self) -> None:
        """configured/inactive → active; a faulted device must be reset first."""
        if self._lifecycle is Lifecycle.FAULT:
            raise DeviceFault(
                f"{self._info.device} is in fault ({self._fault}); it cannot be activated",
                device=self._info.device,
                hint="clear the cause, then reset the fault",
            )
        if self._info.read_only:
            self._lifecycle = Lifecycle.ACTIVE
            return
        self._on_activate()
        self._lifecycle = Lifecycle.ACTIVE

    def deactivate(self) -> None:
        """active → inactive: the cables go to the device's safe state, telemetry goes on."""
        if self._lifecycle is Lifecycle.FAULT:
            return
        self.make_safe()
        self._lifecycle = Lifecycle.INACTIVE

    def reset_fault(self) -> None:
        """fault → inactive, once the backend says its cause is gone."""
        if self._lifecycle is not Lifecycle.FAULT:
            return
        self._check_fault_cleared()
        self._fault = None
        self._lifecycle = Lifecycle.INACTIVE

    def command(self, commands: Sequence[CableCommand]) -> None:
        """Validate every command, then apply all of them (all or none)."""
        device = self._info.device
        if self._info.read_only:
            raise ReadOnlyDevice(
                f"{device} is read-only: it reports its cables but takes no commands",
                device=device,
                hint="drive it by hand (its sliders); read its telemetry instead",
            )
        if self._lifecycle is Lifecycle.FAULT:
            raise DeviceFault(f"{device} is in fault ({self._fault})", device=device,
                              hint="reset the fault before commanding")
        if self._lifecycle is not Lifecycle.ACTIVE:
            raise LifecycleError(
                f"{device} is {self._lifecycle.value}; commands are accepted only when active",
                device=device,
                hint="activate the device first",
            )
        checked = [self._check(c) for c in commands]
        for index, mode, setpoint in checked:
            self._apply(index, mode, setpoint)
            self._modes[index] = mode
            self._setpoints[index] = setpoint

    def make_safe(self, action: SafeAction | None = None) -> None:
        """Put every cable in the safe state (the device's own unless one is given); any lifecycle."""
        action = action or self._info.safe_action
        if self._info.read_only:
            return
        for index, reading in enumerate(self._read()):
            if action is SafeAction.HOLD:
                mode, setpoint = CableMode.POSITION, reading.length_m
            else:
                mode, setpoint = CableMode.RELAXED, 0.0
            self._apply(index, mode, setpoint)
            self._modes[index] = mode
            self._setpoints[index] = setpoint

    def poll(self, now_s: float) -> GroupState:
        """Advance the backend to `now_s` (its own clock) and return the latest state."""
        self._advance(now_s)
        self._now_s = now_s
        return GroupState(
            stamp_s=self._stamp_s(),
            lifecycle=self._lifecycle,
            modes=tuple(self._modes),
            setpoints=tuple(self._setpoints),
            cables=tuple(self._read()),
            fault=self._fault,
        )

    def close(self) -> None:
        """Release the backend (safe state first where the device can still be reached)."""
        self._on_close()

    # --- for subclasses -----------------------------------------------------------------------
    def _fail(self, reason: str) -> None:
        """Enter fault: record why and put the cables in the safe state."""
        if self._lifecycle is Lifecycle.FAULT:
            return
        self._fault = reason
        self._lifecycle = Lifecycle.FAULT
        self.make_safe()

    def _check(self, command: CableCommand) -> tuple[int, CableMode, float]:
        device = self._info.device
        try:
            index = self._info.cable_index(command.cable)
        except KeyError as exc:
            raise SetpointOutOfRange(str(exc.args[0]), device=device) from None
        limits = self._info.cables[index].limits
        name = self._info.cables[index].name
        value = command.setpoint
        bounds = limits.setpoint_range(command.mode)
        if bounds is None:
            return index, command.mode, 0.0
        low, high, unit = bounds
        if not low <= value <= high:
            raise SetpointOutOfRange(
                f"{device}/{name}: {command.mode.value} setpoint {value:g} {unit} is outside "
                f"[{low:g}, {high:g}] {unit}",
                device=device,
                hint="stay within the limits in the device file",
            )
        return index, command.mode, value

    def _stamp_s(self) -> float:
        """The device clock of the latest reading; by default the time last polled."""
        return self._now_s

    def _check_fault_cleared(self) -> None:
        """Raise DeviceFault if the cause of the fault is still there."""

    def _on_activate(self) -> None:
        """Hold every cable where it is, so activation never moves the arm."""
        for index, reading in enumerate(self._read()):
            self._apply(index, CableMode.POSITION, reading.length_m)
            self._modes[index] = CableMode.POSITION
            self._setpoints[index] = reading.length_m

    def _on_close(self) -> None:
        pass

    def _apply(self, index: int, mode: CableMode, setpoint: float) -> None:
        raise NotImplementedError

    def _advance(self, now_s: float) -> None:
        raise NotImplementedError

    def _read(self) -> Sequence[CableReading]:
        raise NotImplementedError
