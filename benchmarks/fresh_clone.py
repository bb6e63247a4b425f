"""The suite as a new machine runs it: fresh clones of HEAD, `./scripts/test`, optionally under a CPU hog.

    python benchmarks/fresh_clone.py                       # 1 fresh clone, idle machine
    python benchmarks/fresh_clone.py --runs 3 --hog 2      # 3 in a row, both cores kept busy meanwhile
    python benchmarks/fresh_clone.py --mujoco 4.0.1        # the lock regenerated against another release

Each run clones the committed HEAD into a temporary folder (what CI sees: nothing untracked, no .venv),
optionally re-locks it with `./scripts/lock --upgrade-package mujoco==V`, runs `./scripts/test` there with
its output in `<clone>/test.log`, and checks that the clone's `pip freeze` equals its lock. The hog is N
Python busy-loops at normal priority, started before the clone and stopped after it. Writes
benchmarks/results/fresh_clone.json (wall time, pytest's closing line, freeze check per run) and prints
a line per run. Exits non-zero if any run failed.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from spirob_fleet.provenance import write_result  # noqa: E402

RESULT = ROOT / "benchmarks" / "results" / "fresh_clone.json"
HOG = "while True: pass"


def _freeze_matches_lock(clone: Path) -> tuple[bool, str]:
    """Does the clone's venv hold exactly its lock's pins? (the check tests/tooling/test_lock.py makes)"""
    proc = subprocess.run([str(clone / ".venv/bin/python"), "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "tests/tooling/test_lock.py::test_this_venv_has_exactly_the_locked_versions"],
                          cwd=clone, capture_output=True, text=True, timeout=120)
    return proc.returncode == 0, proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else proc.stderr


def _mujoco_version(clone: Path) -> str:
    return subprocess.run([str(clone / ".venv/bin/python"), "-c", "import mujoco; print(mujoco.__version__)"],
                          capture_output=True, text=True, timeout=60).stdout.strip()


def one_run(index: int, mujoco: str | None, keep: bool) -> dict[str, Any]:
    """Clone, (re-lock), ./scripts/test; the figures of that run."""
    base = Path(tempfile.mkdtemp(prefix=f"spirob-fresh-{index}-"))
    clone = base / "spirob-fleet"
    subprocess.run(["git", "clone", "--quiet", str(ROOT), str(clone)], check=True, timeout=120)
    if mujoco:
        subprocess.run(["./scripts/lock", "--upgrade-package", f"mujoco=={mujoco}"], cwd=clone, check=True,
                       capture_output=True, timeout=600)
    log = clone / "test.log"
    t0 = time.monotonic()
    with log.open("w") as out:
        code = subprocess.run(["./scripts/test"], cwd=clone, stdout=out, stderr=subprocess.STDOUT,
                              timeout=3600).returncode
    wall_s = time.monotonic() - t0
    text = log.read_text(errors="replace")
    closing = [line for line in text.splitlines() if re.search(r"\d+ (passed|failed)", line)]
    has_venv = (clone / ".venv/bin/python").exists()
    freeze_ok, freeze_line = _freeze_matches_lock(clone) if has_venv else (False, "no venv")
    row = {"run": index, "exit_code": code, "wall_s": round(wall_s, 1),
           "pytest": closing[-1] if closing else None,
           "freeze_equals_lock": freeze_ok, "freeze_check": freeze_line, "mujoco": _mujoco_version(clone),
           "clone": str(clone) if keep or code else None}
    if code:
        row["failures"] = [line for line in text.splitlines() if line.startswith(("FAILED", "ERROR"))]
    elif not keep:
        subprocess.run(["rm", "-rf", str(base)], check=False)
    return row


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=1, help="fresh clones in a row (default 1)")
    parser.add_argument("--hog", type=int, default=0, help="busy loops running meanwhile (default 0)")
    parser.add_argument("--mujoco", help="re-lock each clone with this mujoco release first (e.g. 4.0.1)")
    parser.add_argument("--keep", action="store_true", help="keep the clones (failed ones are always kept)")
    parser.add_argument("--out", type=Path, default=RESULT)
    args = parser.parse_args()
    if args.runs < 1 or args.hog < 0:
        parser.error("--runs must be at least 1 and --hog at least 0")
    hogs = [subprocess.Popen([sys.executable, "-c", HOG]) for _ in range(args.hog)]
    rows = []
    try:
        for i in range(1, args.runs + 1):
            relock = f" (mujoco {args.mujoco})" if args.mujoco else ""
            print(f"run {i}/{args.runs}: fresh clone of HEAD, ./scripts/test{relock}, {args.hog} busy loops",
                  flush=True)
            row = one_run(i, args.mujoco, args.keep)
            rows.append(row)
            print(f"  exit {row['exit_code']}  {row['wall_s']:.0f} s  {row['pytest']}  "
                  f"mujoco {row['mujoco']}  freeze == lock: {row['freeze_equals_lock']}", flush=True)
            for failure in row.get("failures", []):
                print(f"  {failure}")
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
    ok = all(r["exit_code"] == 0 and r["freeze_equals_lock"] for r in rows)
    write_result(args.out, {"runs": rows, "hog_processes": args.hog, "mujoco_relocked": args.mujoco,
                            "all_green": ok})
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
