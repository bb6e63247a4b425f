"""Another process's timestamps mapped onto this process's clock, without the delivery's jitter.

A pose published with its publisher's `stamp_s` arrives after a delay that varies (Zenoh, the
scheduler of a loaded machine, the GIL of a busy agent): stamping it with its arrival time turns that
jitter into jumps of a replayed path (a drone climbing at 0.4 m/s and a 30 ms jitter: a 12 mm jump).
`StampMap` keeps the publisher's own spacing and adds the smallest delay seen (the fastest delivery),
so a mapped time is never later than the arrival. A publisher whose clock restarts (its stamps fall
back by more than `RESTART_S`) starts a new mapping.
"""

from __future__ import annotations

import math

RESTART_S = 1.0
"""A sample delivered this much later than the fastest one so far means the publisher's clock restarted."""


class StampMap:
    """Maps a publisher's stamps to local time: stamp + the smallest (arrival − stamp) seen so far."""

    def __init__(self) -> None:
        self._offset_s: float | None = None

    def local_s(self, stamp_s: float | None, arrival_s: float) -> float:
        """The local time of a sample stamped `stamp_s` that arrived at `arrival_s` (no stamp: arrival)."""
        if stamp_s is None or not math.isfinite(stamp_s):
            return arrival_s
        delay = arrival_s - stamp_s
        if self._offset_s is None or delay < self._offset_s or delay > self._offset_s + RESTART_S:
            self._offset_s = delay
        return stamp_s + self._offset_s
