"""devices/drone.yaml, the drone's typed options, signing keys (never inline) and mode mapping."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from spirob_fleet.device_config import load_device_file
from spirob_fleet.drone.config import SigningKey, SimOptions, drone_settings, key_from_text
from spirob_fleet.drone.modes import (
    Autopilot,
    autopilot_of,
    canonical,
    mode_name,
    mode_request,
    px4_custom_mode,
)
from spirob_fleet.errors import ConfigError

REPO = Path(__file__).resolve().parents[2]


def test_the_shipped_device_file_validates_for_both_backends():
    cfg = load_device_file(REPO / "devices" / "drone.yaml")
    assert cfg.name == "drone" and cfg.kind.value == "drone" and cfg.backend == "sim"
    s = drone_settings(cfg, REPO / "devices")
    assert s.url == "udpout:127.0.0.1:14560"  # the other side of the sim's udpin listen address
    assert s.link.link_loss.timeout_s == 3.0
    real = drone_settings(cfg.model_copy(update={"backend": "mavlink"}))
    assert real.url == "udp:127.0.0.1:14550" and real.link == s.link  # shared through the YAML anchor


def _device(tmp_path: Path, backends: str, backend: str = "sim") -> Path:
    p = tmp_path / "d.yaml"
    p.write_text(f"name: drone\nkind: drone\nbackend: {backend}\nbackends:\n{backends}")
    return p


def test_bad_drone_options_are_config_errors_naming_the_field(tmp_path):
    with pytest.raises(ConfigError, match=r"backends.sim.prearm_delay_s"):
        drone_settings(load_device_file(_device(tmp_path, "  sim: {prearm_delay_s: -1}\n")))
    with pytest.raises(ConfigError, match=r"backends.sim.listen"):
        drone_settings(load_device_file(_device(tmp_path, "  sim: {listen: 'tcp:1.2.3.4'}\n")))
    with pytest.raises(ConfigError, match=r"unknown backend"):
        drone_settings(load_device_file(_device(tmp_path, "  px5: {}\n", backend="px5")))
    with pytest.raises(ConfigError, match=r"no entry"):
        drone_settings(load_device_file(_device(tmp_path, "  sim: {}\n", backend="mavlink")))
    inline = "  sim:\n    link:\n      signing: {name: k, key: 00112233}\n"
    with pytest.raises(ConfigError, match=r"signing"):  # a key written into the file is refused
        drone_settings(load_device_file(_device(tmp_path, inline)))


def test_signing_key_from_a_file_or_an_env_var(tmp_path, monkeypatch):
    hexkey = "ab" * 32
    (tmp_path / "k.key").write_text(hexkey + "\n")
    assert SigningKey(name="k", key_file="k.key").secret(tmp_path) == bytes.fromhex(hexkey)
    monkeypatch.setenv("SPIROB_TEST_KEY", "correct horse battery staple")
    assert (
        SigningKey(name="k", key_env="SPIROB_TEST_KEY").secret()
        == hashlib.sha256(b"correct horse battery staple").digest()
    )
    monkeypatch.delenv("SPIROB_TEST_KEY")
    with pytest.raises(ConfigError, match="SPIROB_TEST_KEY is not set"):
        SigningKey(name="k", key_env="SPIROB_TEST_KEY").secret()
    with pytest.raises(ConfigError, match="cannot read"):
        SigningKey(name="k", key_file="missing.key").secret(tmp_path)
    with pytest.raises(ValueError, match="exactly one"):
        SigningKey(name="k", key_file="a", key_env="B")
    with pytest.raises(ConfigError, match="empty"):
        key_from_text("  \n")


def test_sim_listen_address_maps_to_the_link_url():
    assert SimOptions(listen="udpin:127.0.0.1:15000").link_url() == "udpout:127.0.0.1:15000"
    assert SimOptions(listen="udpout:127.0.0.1:14550").link_url() == "udpin:127.0.0.1:14550"
    assert SimOptions(listen="tcpin:127.0.0.1:5760").link_url() == "tcp:127.0.0.1:5760"


def test_ardupilot_and_px4_modes_map_to_the_same_names():
    assert autopilot_of(3) is Autopilot.ARDUPILOT and autopilot_of(12) is Autopilot.PX4
    assert autopilot_of(0) is Autopilot.OTHER
    for name, number in (("stabilize", 0), ("guided", 4), ("loiter", 5), ("rtl", 6), ("land", 9)):
        assert mode_request(Autopilot.ARDUPILOT, name).custom_mode == number
        assert mode_name(Autopilot.ARDUPILOT, number) == name
    # PX4: custom_mode = main << 16 | sub << 24
    assert mode_name(Autopilot.PX4, px4_custom_mode(6)) == "guided"  # OFFBOARD
    assert mode_name(Autopilot.PX4, px4_custom_mode(4, 3)) == "loiter"  # AUTO.LOITER ("hold")
    assert mode_name(Autopilot.PX4, px4_custom_mode(4, 6)) == "land"
    assert mode_name(Autopilot.PX4, px4_custom_mode(4, 5)) == "rtl"
    assert mode_name(Autopilot.PX4, px4_custom_mode(3)) == "poshold"
    req = mode_request(Autopilot.PX4, "offboard")
    assert (req.base_mode, req.custom_mode, req.custom_sub_mode) == (1, 6, 0)
    req = mode_request(Autopilot.PX4, "hold")
    assert (req.custom_mode, req.custom_sub_mode) == (4, 3)
    assert (
        canonical("AUTO.LAND") == "land"
        and canonical("Offboard") == "guided"
        and canonical("HOLD") == "loiter"
    )
    assert mode_request(Autopilot.ARDUPILOT, "warp") is None
    assert mode_name(Autopilot.ARDUPILOT, 99) == "mode_99"
