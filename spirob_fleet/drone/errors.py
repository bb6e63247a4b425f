"""Typed errors of the drone link, MAVSDK style: each carries the MAV_RESULT, the call and its arguments."""

from __future__ import annotations

from typing import Any

from spirob_fleet.errors import SpirobError

MAV_RESULT_NAMES: dict[int, str] = {
    0: "ACCEPTED",
    1: "TEMPORARILY_REJECTED",
    2: "DENIED",
    3: "UNSUPPORTED",
    4: "FAILED",
    5: "IN_PROGRESS",
    6: "CANCELLED",
}
"""MAV_RESULT values by number (the common dialect's enum), for messages."""


def result_name(result: int | None) -> str:
    """`MAV_RESULT_FAILED`-style name of a result code (or 'no result')."""
    if result is None:
        return "no result"
    return f"MAV_RESULT_{MAV_RESULT_NAMES.get(result, str(result))}"


class DroneError(SpirobError):
    """A drone call failed; `result` is the MAV_RESULT (None if none came), `call` and `args` say which.

    Example: `DroneError(4, "arm()", ())` when the autopilot answers MAV_RESULT_FAILED.
    """

    def __init__(
        self,
        message: str,
        *,
        call: str,
        args: tuple[Any, ...] = (),
        result: int | None = None,
        hint: str | None = None,
    ) -> None:
        self.call = call
        self.call_args = args
        self.result = result
        super().__init__(f"{call}: {message} ({result_name(result)})", hint=hint)


class CommandDenied(DroneError):
    """The autopilot answered COMMAND_ACK with a result other than ACCEPTED.

    Examples: arming before the pre-arm checks pass (FAILED), arming in LAND mode (FAILED),
    take-off while disarmed (FAILED), an unknown command (UNSUPPORTED).
    """


class NotConfirmed(DroneError):
    """The command was accepted but telemetry never showed its effect in time.

    Example: a go-to acknowledged but the vehicle never came within the tolerance (wind, a wall).
    """


class DroneTimeout(DroneError, TimeoutError):
    """No COMMAND_ACK (or no first HEARTBEAT) arrived in time."""


class WrongMode(DroneError):
    """The call needs another flight mode or arming state (e.g. go-to while not in guided)."""


class UnknownMode(DroneError):
    """A mode name the autopilot does not have (e.g. 'offboard' asked of an unknown autopilot)."""


class Cancelled(DroneError):
    """A blocking call was cancelled while it waited on telemetry (`DroneLink.cancel()`).

    Example: a mission aborted during a go-to: the go-to ends, the drone holds where the abort found it.
    """


class LinkLostError(DroneError):
    """The vehicle's heartbeat stopped while a call waited on it."""


class AgentSilent(DroneError):
    """The drone's agent stopped publishing its state while a call waited on it (the agent or the
    fleet is down): nothing more can be learnt of the vehicle through the fleet."""


class LinkSetupError(DroneError):
    """The MAVLink connection could not be opened (bad URL, port in use, serial device missing)."""


class InvalidArgument(DroneError):
    """An argument is out of range or not a finite number (checked before anything is sent)."""
