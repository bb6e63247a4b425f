"""requirements.lock is what pyproject.toml asks for, and what this venv has installed (issue 12)."""

from __future__ import annotations

import importlib.util
import re
from importlib import metadata
from pathlib import Path

from packaging.markers import Marker
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("lockfile", ROOT / "scripts" / "lockfile.py")
assert _spec is not None and _spec.loader is not None
lockfile = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(lockfile)

NOT_LOCKED = {"spirob-fleet", "pip"}
"""The package itself (installed editable from the tree), and the installer venv put there."""


def _pins_here() -> dict[str, str]:
    """name → version of the lock's pins whose environment marker holds on this interpreter."""
    return {canonicalize_name(name): version for name, version, marker in lockfile.pins()
            if marker is None or Marker(marker).evaluate()}


def test_the_lock_was_made_from_pyprojects_dependency_lists() -> None:
    assert lockfile.stale_reason() is None, lockfile.stale_reason()


def test_every_requirement_of_pyproject_is_met_by_a_pin() -> None:
    pins = _pins_here()
    for line in lockfile.requirements():
        req = Requirement(line)
        if req.marker is not None and not req.marker.evaluate():
            continue
        name = canonicalize_name(req.name)
        assert name in pins, f"{req.name} (pyproject: {line!r}) is not in requirements.lock"
        assert req.specifier.contains(pins[name], prereleases=True), (
            f"requirements.lock pins {req.name}=={pins[name]}, outside pyproject's {line!r}")


def test_every_pin_carries_hashes() -> None:
    lines = [line.strip() for line in (ROOT / "requirements.lock").read_text().splitlines()]
    pinned = [i for i, line in enumerate(lines) if "==" in line and not line.startswith(("#", "--"))]
    assert len(pinned) == len(lockfile.pins())
    for i in pinned:
        assert lines[i + 1].startswith("--hash=sha256:"), f"{lines[i]} has no hash"


def test_this_venv_has_exactly_the_locked_versions() -> None:
    pins = _pins_here()
    installed = {canonicalize_name(d.metadata["Name"]): d.version for d in metadata.distributions()}
    wrong = {n: (installed.get(n), v) for n, v in pins.items() if installed.get(n) != v}
    extra = sorted(set(installed) - set(pins) - NOT_LOCKED)
    assert not wrong, f"installed vs locked differ (run ./scripts/bootstrap): {wrong}"
    assert not extra, f"installed but not locked (add them to pyproject.toml and run ./scripts/lock): {extra}"


def test_a_dependency_added_to_pyproject_without_relocking_is_caught(tmp_path: Path) -> None:
    pyproject = tmp_path / "pyproject.toml"
    text = (ROOT / "pyproject.toml").read_text()
    pyproject.write_text(text.replace('dependencies = [\n', 'dependencies = [\n    "requests>=2",\n', 1))
    assert lockfile.digest(pyproject) != lockfile.digest()
    reason = lockfile.stale_reason(pyproject)
    assert reason is not None and "other dependency lists" in reason


def test_a_changed_range_or_extra_changes_the_digest_but_formatting_does_not(tmp_path: Path) -> None:
    text = (ROOT / "pyproject.toml").read_text()
    ranged = tmp_path / "ranged.toml"
    ranged.write_text(re.sub(r'"mujoco[<>=]+[^"]*"', '"mujoco>=4.0,<4.1"', text, count=1))
    reformatted = tmp_path / "reformatted.toml"
    reformatted.write_text(text.replace("dependencies = [\n", "dependencies = [   \n\n", 1))
    assert lockfile.digest(ranged) != lockfile.digest()
    assert lockfile.digest(reformatted) == lockfile.digest()
