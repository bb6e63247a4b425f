"""The error tree of spirob-fleet.

Every error a user can meet derives from `SpirobError`, carries the values that caused it, and
says how to fix it (`hint`). The CLI prints `str(error)` and exits with `exit_code`; it never shows
a traceback for a `SpirobError`.
"""

from __future__ import annotations


class SpirobError(Exception):
    """Base of every spirob-fleet error; `hint` says what the user can do about it."""

    exit_code = 2

    def __init__(self, message: str, *, hint: str | None = None) -> None:
        self.message = message
        self.hint = hint
        super().__init__(message if hint is None else f"{message}\n  hint: {hint}")


class ConfigError(SpirobError):
    """A file or argument given by the user is invalid (device file, mission file, CLI value).

    Example: a device file names an unknown backend; a mission step has a negative timeout.
    """


class DesignError(SpirobError):
    """The spiral parameters are impossible or disagree with each other.

    Example: b <= 0; a tip wider than the base; L and theta0 both given but inconsistent.
    """


class SceneError(SpirobError):
    """A simulation scene cannot be built: unknown object kind, negative size, object inside the arm."""


class CommandError(SpirobError):
    """A device refused a command. `code` is a stable machine-readable reason."""

    code = "rejected"

    def __init__(self, message: str, *, device: str | None = None, hint: str | None = None) -> None:
        self.device = device
        super().__init__(message, hint=hint)


class UnknownDevice(CommandError):
    """No device of that name is alive in the fleet."""

    code = "unknown_device"


class SetpointOutOfRange(CommandError):
    """A setpoint lies outside the cable's limits."""

    code = "out_of_range"


class LifecycleError(CommandError):
    """The device is not in a state that accepts this command (e.g. commands while inactive)."""

    code = "wrong_state"


class NotHomed(LifecycleError):
    """The device does not know where its cables' zero is: it must be homed before it is activated."""

    code = "not_homed"


class ReadOnlyDevice(CommandError):
    """The device only reports its cables (e.g. the pen-handle micro gripper)."""

    code = "read_only"


class DeviceFault(CommandError):
    """The device is in fault (motor silent, over-temperature, emergency stop)."""

    code = "fault"


class NotSupported(CommandError):
    """The device's backend has no such operation (e.g. scene edits on a hardware backend)."""

    code = "not_supported"


class BadRequest(CommandError):
    """A command is malformed: not a bounded JSON object, an unknown op, a field of the wrong type,
    a number out of bounds or not finite, a string over its size cap.

    Example: `{"op": "cables", "commands": [{"cable": true, "mode": "speed"}]}`."""

    code = "bad_request"


class LeaseHeld(CommandError):
    """Another client drives the device (it holds its lease); `holder` names it.

    Example: a second operator sends `cables` while a mission holds the arm's lease."""

    code = "leased"

    def __init__(self, message: str, *, device: str | None = None, hint: str | None = None,
                 holder: str | None = None) -> None:
        self.holder = holder
        super().__init__(message, device=device, hint=hint)


class AgentFailure(CommandError):
    """The agent failed while serving a valid-looking command (a bug or a backend failure); the
    reply says so instead of leaving the client to time out."""

    code = "agent_failure"


class DeviceTimeout(SpirobError, TimeoutError):
    """A device, agent or link did not answer in time."""


COMMAND_ERRORS: dict[str, type[CommandError]] = {
    cls.code: cls for cls in (CommandError, UnknownDevice, SetpointOutOfRange, LifecycleError, NotHomed,
                              ReadOnlyDevice, DeviceFault, NotSupported, BadRequest, LeaseHeld,
                              AgentFailure)
}
"""Command error classes by their `code`, so an error can cross Zenoh and be raised again."""
