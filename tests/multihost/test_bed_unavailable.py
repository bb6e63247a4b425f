"""Where namespaces cannot be made, the bed says why (the suite skips with that reason)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest

from tests.multihost.bed import ROOT


@pytest.mark.skipif(os.geteuid() != 0 or shutil.which("setpriv") is None,
                    reason="needs root and setpriv to run as another user")
def test_without_root_the_bed_names_the_reason() -> None:
    code = "from tests.multihost.bed import unavailable; print(unavailable())"
    out = subprocess.run(["setpriv", "--reuid", "nobody", "--regid", "nogroup", "--clear-groups",
                          sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "need root" in out.stdout
