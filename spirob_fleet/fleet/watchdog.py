"""The driving client's watchdog: armed by motion commands, fed by any command or keep-alive."""

from __future__ import annotations


class Watchdog:
    """Fires once when an armed watchdog goes `timeout_s` without being fed."""

    def __init__(self, timeout_s: float) -> None:
        if not timeout_s > 0:
            raise ValueError(f"watchdog timeout must be > 0 s, got {timeout_s}")
        self.timeout_s = timeout_s
        self._armed = False
        self._last_s = 0.0

    @property
    def armed(self) -> bool:
        return self._armed

    def arm(self, now_s: float) -> None:
        """Start watching (a client has started driving the device)."""
        self._armed = True
        self._last_s = now_s

    def feed(self, now_s: float) -> None:
        """The client is still there."""
        self._last_s = now_s

    def disarm(self) -> None:
        """Nobody is driving any more (deactivated, made safe, or fired)."""
        self._armed = False

    def expired(self, now_s: float) -> bool:
        """True once when armed and silent for longer than the timeout; it disarms itself then."""
        if self._armed and now_s - self._last_s > self.timeout_s:
            self._armed = False
            return True
        return False

    def silent_s(self, now_s: float) -> float:
        """How long since the last feed."""
        return now_s - self._last_s

    def excuse(self, duration_s: float, now_s: float) -> None:
        """The device could not hear its client for `duration_s` (its own stall): do not count it as
        silence. The deadline moves on by that much, never past a full timeout from `now_s`."""
        if duration_s > 0:
            self._last_s = min(self._last_s + duration_s, now_s)
