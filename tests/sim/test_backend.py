"""The sim backend behind the cable interface, for each of the paper's devices, and the world's extras."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from spirob_fleet.backends import create_backend
from spirob_fleet.backends.sim import SimCableGroup, create
from spirob_fleet.cable import CableCommand, CableGroup, CableMode, Lifecycle
from spirob_fleet.device_config import load_device_file
from spirob_fleet.errors import ReadOnlyDevice, SetpointOutOfRange

from .conftest import drone_arm_config, gripper_config, micro_config

DEVICES = Path(__file__).resolve().parents[2] / "devices"


@pytest.mark.parametrize("name", ["planar_arm", "drone_arm", "array_gripper", "micro_gripper"])
def test_device_files_build_a_simulated_device(name):
    path = DEVICES / f"{name}.yaml"
    if not path.exists():
        pytest.skip(f"{path} is not in this checkout")
    group = create_backend(load_device_file(path))
    try:
        assert isinstance(group, SimCableGroup) and isinstance(group, CableGroup)
        state = group.poll(100.0)  # any clock: the first poll fixes the epoch
        state = group.poll(100.05)
        assert state.stamp_s == pytest.approx(100.05, abs=1e-6)
        assert len(state.cables) == len(group.info.cables)
        assert all(math.isfinite(c.length_m) for c in state.cables)
    finally:
        group.close()


def test_sim_clock_follows_poll(planar):
    planar.poll(5.0)
    planar.poll(5.25)
    assert planar.world.time_s == pytest.approx(0.25, abs=1e-9)


def test_commands_need_activation_and_limits(planar):
    from spirob_fleet.errors import LifecycleError

    with pytest.raises(LifecycleError):
        planar.command([CableCommand(cable="left", mode=CableMode.SPEED, setpoint=-0.01)])
    planar.activate()
    assert planar.lifecycle is Lifecycle.ACTIVE
    with pytest.raises(SetpointOutOfRange):
        planar.command([CableCommand(cable="left", mode=CableMode.FORCE, setpoint=500.0)])


def test_position_mode_pulls_the_cable_to_its_length(planar):
    planar.poll(0.0)
    planar.activate()
    planar.command([CableCommand(cable="left", mode=CableMode.POSITION, setpoint=-0.03),
                    CableCommand(cable="right", mode=CableMode.RELAXED)])
    for k in range(1, 101):
        state = planar.poll(0.01 * k)
    assert state.cables[0].length_m == pytest.approx(-0.03, abs=0.001)
    assert state.cables[0].tension_n > 0.5  # holding the bent arm against its elastic layer


def test_micro_gripper_is_read_only_and_moves_with_its_sliders():
    group = create(micro_config())
    try:
        group.poll(0.0)
        with pytest.raises(ReadOnlyDevice):
            group.command([CableCommand(cable="left", mode=CableMode.SPEED, setpoint=-0.001)])
        straight = group.body_points().copy()
        group.set_sliders([-0.002, 0.0015])
        for k in range(1, 51):
            state = group.poll(0.01 * k)
        assert state.cables[0].length_m == pytest.approx(-0.002, abs=1e-4)
        assert state.cables[0].tension_n > 0.0
        moved = float(np.linalg.norm(group.body_points()[0] - straight[0]))
        assert moved > 0.001  # the 1 cm gripper's tip swung by more than a millimetre
        with pytest.raises(SetpointOutOfRange):
            group.set_sliders([-0.5, 0.0])
    finally:
        group.close()


def test_hanging_arm_follows_its_mount():
    group = create(drone_arm_config())
    try:
        group.poll(0.0)
        base_before = group.body_points()[-1].copy()
        group.set_mount_pose((1.0, 2.0, 3.0), (1.0, 0.0, 0.0, 0.0))
        group.poll(0.2)
        points = group.body_points()
        assert points[-1] - base_before == pytest.approx([1.0, 2.0, 3.0 - 1.026], abs=0.02)
        assert points[0][2] < points[-1][2] - 0.8  # the tip hangs about a metre below the base
    finally:
        group.close()


def test_gripper_outer_group_curls_all_six_arms_outwards():
    group = create(gripper_config())
    try:
        group.poll(0.0)
        group.activate()
        group.command([CableCommand(cable="outer", mode=CableMode.FORCE, setpoint=30.0),
                       CableCommand(cable="inner", mode=CableMode.RELAXED)])
        for k in range(1, 31):
            group.poll(0.05 * k)
        points = group.body_points().reshape(6, -1, 3)
        tips, bases = points[:, 0, :2], points[:, -1, :2]
        outward = np.einsum("ij,ij->i", tips - bases, bases) / np.linalg.norm(bases, axis=1)
        assert (outward > 0.02).all()  # every tip moved away from the gripper's axis
    finally:
        group.close()


@pytest.mark.parametrize(("option", "solver"), [({}, "mjSOL_PGS"), ({"solver": "newton"}, "mjSOL_NEWTON")])
def test_the_gripper_solves_with_pgs_unless_its_file_names_a_solver(option, solver):
    import mujoco

    group = create(gripper_config(arms=1, **option))
    try:
        assert group.world.model.opt.solver == getattr(mujoco.mjtSolver, solver)
    finally:
        group.close()


def test_an_unknown_solver_is_refused_by_name():
    from spirob_fleet.errors import ConfigError

    with pytest.raises(ConfigError, match="solver"):
        create(gripper_config(solver="gauss"))


def test_objects_fall_rest_and_touch(planar):
    planar.poll(0.0)
    ball = planar.add_object({"kind": "sphere", "name": "ball", "diameter_m": 0.04,
                              "position_m": (0.3, 0.1, 0.1)})
    assert ball == "ball"
    for k in range(1, 51):
        planar.poll(0.01 * k)
    (_, _, z), quat = planar.object_poses()["ball"]
    assert z == pytest.approx(0.02, abs=0.002)  # resting on the table
    assert len(quat) == 4
    assert planar.contact_force_n("ball") == 0.0
    planar.remove_object("ball")
    assert planar.object_poses() == {}
