"""`mission validate` refuses every broken file with a clear error (never a traceback, never after
minutes), checks missions against the device files, and reports every file, not only the first bad one."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from spirob_fleet.cli import main
from spirob_fleet.errors import ConfigError
from spirob_fleet.yamlio import MAX_YAML_BYTES, read_yaml
from tests.mission.conftest import DEVICES

GOOD = """name: ok_mission
steps:
  - type: activate
    devices: [planar_arm]
  - type: cables
    device: planar_arm
    set: [{cable: left, mode: speed, setpoint: 2 cm/s}]
"""


def _bomb(levels: int = 8) -> str:
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, levels + 1):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return "\n".join(lines) + "\nname: bomb\nsteps: [{type: activate, devices: [planar_arm]}]\n"


BROKEN: dict[str, tuple[bytes | str, str]] = {
    # file name: (content, what the error must say)
    "garbage.yaml": (bytes(range(256)) * 4, "not UTF-8"),
    "latin1.yaml": ("name: caf\xe9\nsteps: []\n".encode("latin-1"), "not UTF-8"),
    "nul.yaml": (b"name: x\x00\nsteps: []\n", "NUL"),
    "deep.yaml": ("x: " + "[" * 300 + "]" * 300 + "\n", "nested"),
    "deep_map.yaml": ("".join("  " * i + f"k{i}:\n" for i in range(100)) + "  " * 100 + "v: 1\n", "nested"),
    "bomb.yaml": (_bomb(), "expands to more than"),
    "aliases.yaml": ("a: &a 1\nb: [" + ", ".join(["*a"] * 300) + "]\n", "aliases"),
    "dup_name.yaml": ("name: first\nname: second\nsteps: [{type: activate, devices: [planar_arm]}]\n",
                      "duplicate key 'name'"),
    "unknown_device.yaml": (GOOD.replace("planar_arm]", "ghost_arm]"), "'ghost_arm' is in no device file"),
    "too_fast.yaml": (GOOD.replace("2 cm/s", "500"), "speed setpoint 500 m/s is outside its limits"),
    "unknown_cable.yaml": (GOOD.replace("cable: left", "cable: middle"), "has no cable 'middle'"),
    "dragon.yaml": (GOOD + "scene:\n  planar_arm:\n    - {kind: dragon}\n", "unknown object kind 'dragon'"),
    "nan_object.yaml": (GOOD + "scene:\n  planar_arm:\n    - {kind: sphere, position_m: [.nan, 0, 0]}\n",
                        "finite"),
    "nan_scene_step.yaml": (GOOD + "  - type: scene\n    device: planar_arm\n    add: [{kind: box, "
                            "position_m: [0, .inf, 0]}]\n", "finite"),
    "not_mapping.yaml": ("- just\n- a list\n", "must be a mapping"),
    "bad_yaml.yaml": ("name: [unclosed\n", "not valid YAML"),
    "python_tag.yaml": ("name: !!python/object/apply:os.system ['echo hi']\nsteps: []\n", "not valid YAML"),
    "empty.yaml": ("", "must be a mapping"),
}


@pytest.fixture
def broken(tmp_path: Path) -> dict[Path, str]:
    files = {}
    for name, (content, expect) in BROKEN.items():
        path = tmp_path / name
        path.write_bytes(content if isinstance(content, bytes) else content.encode())
        files[path] = expect
    huge = tmp_path / "huge.yaml"
    with huge.open("wb") as f:  # 50 MB, sparse: refused by its size before it is read
        f.truncate(50 * 1024 * 1024)
    files[huge] = "at most"
    return files


def test_every_broken_file_is_reported_with_a_clear_error(broken, tmp_path, capsys):
    good = tmp_path / "good.yaml"
    good.write_text(GOOD)
    files = [good, *broken]
    t0 = time.perf_counter()
    code = main(["mission", "validate", "--devices", str(DEVICES), *map(str, files)])
    elapsed = time.perf_counter() - t0
    out, err = capsys.readouterr()
    assert code == 2
    assert "Traceback" not in out + err
    assert f"{good}: ok" in out
    blocks = _blocks(out)
    for path, expect in broken.items():
        assert f"{path}: INVALID" in blocks, f"{path.name} not reported:\n{out}"
        assert expect in blocks[f"{path}: INVALID"], f"{path.name}: {blocks[f'{path}: INVALID']}"
    assert f"{len(broken)} of {len(files)} mission files are invalid" in err
    assert elapsed < 60  # generous for a loaded machine; the bomb alone took 38 s before


def _blocks(out: str) -> dict[str, str]:
    blocks: dict[str, str] = {}
    current = None
    for line in out.splitlines():
        if line.endswith(": INVALID") or ": ok" in line:
            current = line
            blocks[current] = ""
        elif current is not None:
            blocks[current] += line + "\n"
    return blocks


def test_the_shipped_missions_validate_against_the_shipped_devices(capsys):
    missions = sorted((DEVICES.parent / "missions").glob("*.yaml"))
    assert main(["mission", "validate", "--devices", str(DEVICES), *map(str, missions)]) == 0
    out = capsys.readouterr().out
    assert out.count(": ok") == len(missions)


def test_the_bounded_reader_keeps_what_yaml_allows(tmp_path):
    path = tmp_path / "anchors.yaml"
    path.write_text("base: &b {x: 1, y: 2}\nthis: *b\nmerged: {<<: *b, y: 3}\n")
    data, _ = read_yaml(path)
    assert data == {"base": {"x": 1, "y": 2}, "this": {"x": 1, "y": 2}, "merged": {"x": 1, "y": 3}}
    big = tmp_path / "big.yaml"
    big.write_text("x: '" + "a" * (MAX_YAML_BYTES + 1) + "'\n")
    with pytest.raises(ConfigError, match="at most"):
        read_yaml(big)
