"""Steps that act on an arm's physics start on its clock: waiting for a lagging simulation.

A simulated device slower than real time lags behind the device clock. Its agent reports how far
(`sim_lag_s`, with each `state` reply) and replays its mount's path faithfully, later
(fleet/agent.py lets it fall SIM_MAX_LAG_S behind before its clock skips ahead). The drone flies in
real time meanwhile. A step that commands the arm for where the drone is *now* (the whip from its
hover point, the release once the barrel is down) or judges what the arm's physics did (did the
barrel rise with the climb) must first let the simulation get to *now*. Otherwise it acts on an arm
still hanging where the drone was seconds ago. Measured (issue #14, live `up` on this 2-core host):
the drone_arm simulation ran at ~0.65× real time even idle, and the first five of a mission's 8
whips started with the simulated mount 0.36–0.60 m short of the hover point, still on the descent.

`DeviceSync` takes the device clock's time (`FleetPort.device_clock_s`) when it starts and is
reached once the device's telemetry stamps get there. On hardware, and for in-process devices on one
simulated clock, there is no lag to tell, and it is reached at once.
"""

from __future__ import annotations

from spirob_fleet.mission.context import MissionContext, MissionError

SYNC_WALL_S = 1200.0
"""The longest wait (mission time) for a simulation to catch up: a simulation at half real time
needs twice its lag, and the agent lets it lag SIM_MAX_LAG_S (600 s) before it skips ahead."""
STILL_WALL_S = 5.0
"""A device clock that has not moved for this long (mission time) is not lagging: it is silent."""


class DeviceSync:
    """Reached once `device`'s telemetry is stamped at or after the device clock of the moment it
    was made."""

    def __init__(self, ctx: MissionContext, device: str) -> None:
        self.device = device
        self.target_s = ctx.fleet.device_clock_s(device)
        self.started_s = ctx.now_s()
        self.waited_s = 0.0
        """Mission time spent waiting so far."""
        self._stamp_s: float | None = None
        self._moved_s = self.started_s

    def reached(self, ctx: MissionContext) -> bool:
        """Whether the device's simulation has got there; MissionError when its clock stands still
        for STILL_WALL_S or it has not got there in SYNC_WALL_S."""
        if self.target_s is None:
            return True
        stamp = float(ctx.fleet.state(self.device).stamp_s)
        now = ctx.now_s()
        self.waited_s = now - self.started_s
        if stamp >= self.target_s:
            return True
        if stamp != self._stamp_s:
            self._stamp_s, self._moved_s = stamp, now
        elif now - self._moved_s > STILL_WALL_S:
            raise MissionError(f"{self.device}'s clock stood still for {STILL_WALL_S:g} s while the step "
                               "waited for its simulation (no telemetry?)",
                               hint="check the device's agent (spirob-fleet status)")
        if self.waited_s > SYNC_WALL_S:
            raise MissionError(f"{self.device}'s simulation is still {self.target_s - stamp:.1f} s behind "
                               f"after {SYNC_WALL_S:g} s of waiting",
                               hint="run fewer simulations on this host (spirob-fleet up --only …)")
        return False
