"""Bad scene input gives a SceneError that says what is wrong and how to fix it."""

from __future__ import annotations

import pytest

from spirob_fleet.backends.sim import create
from spirob_fleet.errors import ConfigError, SceneError
from spirob_fleet.sim.objects import parse_object

from .conftest import planar_config


def test_object_inside_the_arm_is_refused(planar):
    with pytest.raises(SceneError) as info:
        planar.add_object({"kind": "sphere", "diameter_m": 0.03, "position_m": (0.2, 0.0, 0.04)})
    assert "overlaps arm" in str(info.value) and info.value.hint
    assert planar.object_poses() == {}  # the refused object is not left behind
    name = planar.add_object({"kind": "sphere", "diameter_m": 0.03, "position_m": (0.2, 0.2, 0.02)})
    assert list(planar.object_poses()) == [name]


def test_negative_size_is_refused():
    with pytest.raises(SceneError) as info:
        parse_object({"kind": "cylinder", "diameter_m": -0.05})
    assert "diameter_m" in str(info.value) and "positive" in info.value.hint


def test_unknown_kind_is_refused_with_the_known_ones():
    with pytest.raises(SceneError) as info:
        parse_object({"kind": "banana", "diameter_m": 0.05})
    assert "banana" in str(info.value) and "cylinder" in info.value.hint


def test_unknown_field_is_refused():
    with pytest.raises(SceneError, match="radius_m"):
        parse_object({"kind": "sphere", "radius_m": 0.05})


def test_bad_objects_in_the_device_file_fail_at_create():
    with pytest.raises(SceneError, match="overlaps"):
        create(planar_config(objects=[{"kind": "box", "size_m": [0.05, 0.05, 0.05],
                                       "position_m": [0.1, 0.0, 0.04]}]))


def test_bad_sim_option_is_a_config_error():
    with pytest.raises(ConfigError, match="stiffness_scale"):
        create(planar_config(stiffness_scale=-1))
    with pytest.raises(ConfigError, match="no_such_option"):
        create(planar_config(no_such_option=1))
    with pytest.raises(ConfigError, match="friction_cone"):
        create(planar_config(friction_cone="conical"))


def test_scene_that_does_not_fit_the_design():
    with pytest.raises(SceneError, match="3-cable"):
        create(planar_config(scene="hanging"))


def test_mount_on_a_table_arm(planar):
    with pytest.raises(SceneError, match="no moving mount"):
        planar.set_mount_pose((0, 0, 1), (1, 0, 0, 0))
