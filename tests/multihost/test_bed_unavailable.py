"""Where namespaces cannot be made, the bed says why (the suite skips with that reason)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from tests.multihost.bed import ROOT


@pytest.mark.skipif(os.geteuid() != 0 or shutil.which("setpriv") is None,
                    reason="needs root and setpriv to run as another user")
def test_without_root_the_bed_names_the_reason() -> None:
    # the bed's module (stdlib only, and tests/readiness.py) in a folder user nobody can read: a fresh
    # clone may sit in one it cannot (tempfile's folders and ~root are 0700)
    shared = Path(tempfile.mkdtemp(prefix="spirob-bed-"))
    try:
        shared.chmod(0o755)
        for rel in ("tests/__init__.py", "tests/readiness.py", "tests/multihost/__init__.py",
                    "tests/multihost/bed.py"):
            (shared / rel).parent.mkdir(parents=True, exist_ok=True)
            src = ROOT / rel
            (shared / rel).write_text(src.read_text() if src.exists() else "")
        code = "from tests.multihost.bed import unavailable; print(unavailable())"
        out = subprocess.run(["setpriv", "--reuid", "nobody", "--regid", "nogroup", "--clear-groups",
                              os.path.realpath(sys.executable), "-c", code], capture_output=True,
                             text=True, cwd=shared, env={**os.environ, "PYTHONPATH": str(shared)},
                             timeout=60)
    finally:
        shutil.rmtree(shared, ignore_errors=True)
    assert out.returncode == 0, out.stderr
    assert "need root" in out.stdout
