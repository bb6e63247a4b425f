"""What requirements.lock was made from, and whether it still matches pyproject.toml.

`scripts/lock` writes the digest of pyproject's dependency lists into the lock's header; `scripts/bootstrap`
and `tests/test_lock.py` recompute it, so a dependency changed in pyproject.toml without re-locking is
caught before anything installs. Standard library only: it runs on a fresh machine before the venv exists.

    python3 scripts/lockfile.py digest        # the digest of pyproject.toml's dependency lists
    python3 scripts/lockfile.py build-reqs    # [build-system] requires, one a line (locked too)
    python3 scripts/lockfile.py check         # exit 1, saying what to run, if the lock is stale
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
import tomllib
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = ROOT / "pyproject.toml"
LOCK = ROOT / "requirements.lock"
EXTRAS = ("test", "hardware")
"""The optional groups the lock installs (scripts/bootstrap sets up the developer's and CI's venv)."""
DIGEST_LINE = "# pyproject-deps-sha256: "
_PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;\\]+)\s*(?:;\s*([^\\]+?))?\s*\\?$")


def lock_inputs(pyproject: Path = PYPROJECT) -> dict[str, Any]:
    """Everything in pyproject.toml that decides what the lock must contain."""
    data = tomllib.loads(pyproject.read_text(encoding="utf-8"))
    project = data["project"]
    optional = project.get("optional-dependencies", {})
    return {
        "requires-python": project.get("requires-python", ""),
        "dependencies": sorted(project.get("dependencies", [])),
        "extras": {name: sorted(optional.get(name, [])) for name in EXTRAS},
        "build-system": sorted(data.get("build-system", {}).get("requires", [])),
    }


def requirements(pyproject: Path = PYPROJECT) -> list[str]:
    """Every requirement string the lock must satisfy: runtime, the locked extras and the build backend."""
    inputs = lock_inputs(pyproject)
    extras = [r for name in EXTRAS for r in inputs["extras"][name]]
    return [*inputs["dependencies"], *extras, *inputs["build-system"]]


def digest(pyproject: Path = PYPROJECT) -> str:
    """sha256 of the lock's inputs, in a canonical JSON form."""
    canonical = json.dumps(lock_inputs(pyproject), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()


def recorded_digest(lock: Path = LOCK) -> str | None:
    """The digest the lock's header says it was made from (None if it has none)."""
    for line in lock.read_text(encoding="utf-8").splitlines():
        if line.startswith(DIGEST_LINE):
            return line[len(DIGEST_LINE):].strip()
    return None


def pins(lock: Path = LOCK) -> list[tuple[str, str, str | None]]:
    """(name, version, environment marker or None) of every `name==version` line of the lock."""
    found = []
    for line in lock.read_text(encoding="utf-8").splitlines():
        match = _PIN.match(line.strip())
        if match:
            found.append((match.group(1), match.group(2), match.group(3)))
    return found


def stale_reason(pyproject: Path = PYPROJECT, lock: Path = LOCK) -> str | None:
    """Why the lock does not match pyproject.toml, or None when it does."""
    if not lock.exists():
        return f"{lock.name} is missing"
    recorded, wanted = recorded_digest(lock), digest(pyproject)
    if recorded != wanted:
        return (f"{lock.name} was made from other dependency lists than pyproject.toml has now "
                f"(lock header {recorded}, pyproject {wanted})")
    return None


def main(argv: list[str]) -> int:
    command = argv[1] if len(argv) > 1 else "check"
    if command == "digest":
        print(digest())
        return 0
    if command == "build-reqs":
        print("\n".join(lock_inputs()["build-system"]))
        return 0
    if command == "check":
        reason = stale_reason()
        if reason:
            print(f"error: {reason}. Run ./scripts/lock to update it on purpose, then commit it.",
                  file=sys.stderr)
            return 1
        return 0
    print(f"usage: {argv[0]} digest | build-reqs | check", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
