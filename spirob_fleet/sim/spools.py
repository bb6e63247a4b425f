"""Spools in the model: where the cables end and the motors pull.

A spool is a body on a slide joint whose travel is cable length (pulling in moves it away from
the arm, along the cable's last, straight segment). Each cable it winds runs from the arm's exit
site to a site on the spool body, so the cable's length changes one for one with the spool's
travel. The cable (tendon) is limited to the length it had at the start: it cannot stretch, but it
can go slack — the spool may pay out more than the arm takes up, and a pulling spool only tightens
it. The rotor's inertia, reflected to the cable (J / r²), is the slide joint's armature, set once
the motor is known; the motor's force acts on the joint (positive pulls in). A spool that winds
several cables (the array gripper's groups) shares its pull among them as the geometry decides.

This keeps the cable–spool contact inside MuJoCo's constraint solver (implicit, no slack logic in
Python) and the spool a separate degree of freedom (the arm's mass matrix stays as it is).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco

SPOOL_OFFSET_M = 1.0
"""Distance from a cable's exit site to its site on the spool, along the pull direction: a straight
virtual lead, longer than any payout, so the spool's site never reaches the exit (there the lead's
length would turn round and stop the spool)."""


@dataclass
class SpoolHandle:
    """Names of a spool's joint, actuator and cables, and their ids once compiled (`resolve`)."""

    name: str
    joint_name: str
    actuator_name: str
    tendon_names: list[str]
    qpos_adr: int = -1
    dof_adr: int = -1
    actuator_id: int = -1
    tendon_ids: list[int] = field(default_factory=list)

    def resolve(self, model: mujoco.MjModel) -> None:
        """Look up the ids of the spool's parts in a compiled model."""
        joint = model.joint(self.joint_name)
        self.qpos_adr = int(joint.qposadr[0])
        self.dof_adr = int(joint.dofadr[0])
        self.actuator_id = int(model.actuator(self.actuator_name).id)
        self.tendon_ids = [int(model.tendon(n).id) for n in self.tendon_names]


def add_spool(spec: mujoco.MjSpec, parent: mujoco.MjsBody, name: str, axis: tuple[float, float, float],
              cables: list[tuple[object, tuple[float, float, float]]], scale: float = 1.0) -> SpoolHandle:
    """A spool under `parent` sliding along `axis` (parent frame, the pull direction).

    `cables` are (MjsTendon, exit site position in the parent frame); each gets a site on the spool
    SPOOL_OFFSET_M beyond its exit along the axis, and ends there.
    """
    body = parent.add_body(name=name)
    joint = f"{name}_travel"
    body.add_joint(name=joint, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(axis), armature=1e-3)
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.002 * scale, 0, 0], mass=1e-6,
                  contype=0, conaffinity=0, rgba=[0.9, 0.2, 0.2, 1])
    names = []
    for k, (tendon, exit_pos) in enumerate(cables):
        site = f"{name}_s{k}"
        pos = [exit_pos[i] + SPOOL_OFFSET_M * scale * axis[i] for i in range(3)]
        body.add_site(name=site, pos=pos, size=[0.001 * scale])
        tendon.wrap_site(site)
        names.append(tendon.name)
    actuator = f"{name}_motor"
    spec.add_actuator(name=actuator, trntype=mujoco.mjtTrn.mjTRN_JOINT, target=joint)
    return SpoolHandle(name, joint, actuator, names)
