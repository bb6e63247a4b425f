"""The 2-cable arm wraps a fixed 50 mm cylinder over more than half its circumference (paper, Fig. 2B/3A).

The paper's grasping strategy, with its forces in the cable interface's force mode: pack the arm
with the left cable (F1), raise the right cable (F2) so that the base uncurls and the packed distal
part reaches out, then — the object touching the outside of the reaching roll — let F1 go to zero
so the body unrolls onto the object ("climbing"), and finally raise F2 to grasp. The cylinder is
placed where the reach ends, against the outside of unit 16; as in the paper's Fig. 3C, where
the object meets the arm matters: in this model, meeting it at units 15–17 wraps 180–265°,
nearer the tip or the base only 100–150° (measured with F2 = 22–28 N).

Wrap is measured as the paper defines it: the contact points' angles around the cylinder's axis
cover more than 180° (360° minus the largest gap between them).
"""

from __future__ import annotations

import math

import numpy as np

from spirob_fleet.cable import CableCommand, CableMode

RADIUS_M = 0.025
F_PACK_N, F_REACH_N, F_GRASP_N = 30.0, 28.0, 60.0
CONTACT_UNIT = 16


class _Driver:
    def __init__(self, group):
        self.group, self.t = group, 0.0

    def forces(self, left_n: float, right_n: float) -> None:
        self.group.command([CableCommand(cable="left", mode=CableMode.FORCE, setpoint=left_n),
                            CableCommand(cable="right", mode=CableMode.FORCE, setpoint=right_n)])

    def ramp(self, seconds: float, left: tuple[float, float], right: tuple[float, float]) -> None:
        n = round(seconds / 0.01)
        for k in range(1, n + 1):
            f = k / n
            self.forces(left[0] + (left[1] - left[0]) * f, right[0] + (right[1] - right[0]) * f)
            self.t += 0.01
            self.group.poll(self.t)


def _coverage_deg(world, name: str, centre: np.ndarray) -> float:
    geoms = world._object_geoms[name]
    angles = []
    for i in range(world.data.ncon):
        c = world.data.contact[i]
        if int(c.geom[0]) in geoms or int(c.geom[1]) in geoms:
            angles.append(math.degrees(math.atan2(c.pos[1] - centre[1], c.pos[0] - centre[0])))
    if len(angles) < 2:
        return 0.0
    a = np.sort(angles)
    return float(360.0 - np.diff(np.concatenate([a, [a[0] + 360.0]])).max())


def test_arm_wraps_a_50mm_cylinder_over_half_its_circumference(planar):
    drive = _Driver(planar)
    planar.poll(0.0)
    planar.activate()
    drive.ramp(1.5, (F_PACK_N, F_PACK_N), (0.0, 0.0))  # packing
    drive.ramp(1.0, (F_PACK_N, F_PACK_N), (0.0, F_REACH_N))  # reaching: the base uncurls first
    drive.ramp(0.5, (F_PACK_N, F_PACK_N), (F_REACH_N, F_REACH_N))
    world = planar.world
    bend = np.degrees(world.data.qpos[: planar.design.n_units - 1])[::-1]  # tip joint first
    assert (np.abs(bend[:10]) > 29).all() and (np.abs(bend[-3:]) < 10).all()  # distal packed, base out

    body = world.arms[0].body_ids[CONTACT_UNIT]
    axes = world.data.xmat[body].reshape(3, 3)
    unit = planar.design.units[CONTACT_UNIT]
    mid = world.data.xpos[body] + axes[:, 0] * unit.length_m / 2
    centre = mid - axes[:, 1] * (unit.width_m / 2 + RADIUS_M + 0.003)  # outside of the roll (-y)
    name = planar.add_object({"kind": "cylinder", "diameter_m": 2 * RADIUS_M, "height_m": 0.12,
                              "position_m": (float(centre[0]), float(centre[1]), 0.06), "fixed": True})

    drive.ramp(2.0, (F_PACK_N, 0.0), (F_REACH_N, F_REACH_N))  # wrapping: climb onto the surface
    drive.ramp(0.5, (0.0, 0.0), (F_REACH_N, F_REACH_N))
    wrapped = _coverage_deg(world, name, centre)
    drive.ramp(0.5, (0.0, 0.0), (F_REACH_N, F_GRASP_N))  # grasping
    drive.ramp(0.5, (0.0, 0.0), (F_GRASP_N, F_GRASP_N))
    grasped = _coverage_deg(world, name, centre)
    units = world.touching_units(name)
    force = planar.contact_force_n(name)
    print(f"\nwrapped {wrapped:.0f}°, grasped {grasped:.0f}° of the 50 mm cylinder; units touching {units}; "
          f"contact force {force:.1f} N")
    assert wrapped > 180.0 and grasped > 180.0
    assert len(units) >= 4
