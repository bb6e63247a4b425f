"""The `check_placed` step: does a put-down object stand where it was put? Judged in its simulation.

`set_down` ends when the load cables feel the surface take the weight, and the release lets go. Both
are judged from the cables, which cannot tell whether the barrel then stood or tipped over. Live, a
mission whose put-down pressed the barrel onto its rim ended in success with the barrel on its side
(issue #14: 2 of 10 runs). In simulation the scene can tell: this step waits until the device's
simulation has caught up with the moment the step starts (it may lag real time by a minute after a
carry; mission/device_sync.py), then fails unless the object stands within `max_tilt_deg` of
upright. On hardware there is no scene to judge from: the step says so (`judged: false`) and succeeds.
"""

from __future__ import annotations

from spirob_fleet.drone.frames import tilt_deg
from spirob_fleet.errors import SpirobError
from spirob_fleet.mission.behaviour import Behaviour, Status
from spirob_fleet.mission.context import MissionContext
from spirob_fleet.mission.device_sync import DeviceSync


class CheckPlacedBehaviour(Behaviour):
    """Wait for the simulation to reach the device clock, then judge the object's tilt."""

    def start(self, ctx: MissionContext) -> None:
        self._sync = DeviceSync(ctx, self.step.device)

    def update(self, ctx: MissionContext) -> Status:
        step = self.step
        if not self._sync.reached(ctx):
            return Status.RUNNING
        self.measured["device_sync_s"] = round(self._sync.waited_s, 2)
        if not ctx.fleet.is_simulated(step.device):
            return self.succeed("not judged: no scene on hardware", judged=False)
        actual = ctx.scene_names.get((step.device, step.object))
        if actual is None:
            return self.fail(f"{step.object!r} is not an object the mission put in {step.device}'s scene")
        try:
            poses = ctx.fleet.object_poses(step.device)
        except SpirobError as exc:
            return self.fail(f"{step.device} could not tell where {step.object!r} is: {exc}")
        if actual not in poses:
            return self.fail(f"{step.object!r} is no longer in {step.device}'s scene")
        position, quat = poses[actual]
        tilt = tilt_deg(quat)
        self.measured.update(judged=True, tilt_deg=round(tilt, 1),
                             position_m=[round(float(v), 3) for v in position])
        if tilt > step.max_tilt_deg:
            return self.fail(f"{step.object!r} is tilted {tilt:.0f}° (more than {step.max_tilt_deg:g}°): "
                             "it did not stay standing where it was put")
        return self.succeed(f"{step.object!r} stands ({tilt:.0f}° from upright)")
