"""benchmarks/drone_grasp.py's draws, refusals and the merge of one seed's parts (no trial is run here)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from tests.benchmark_script import load_benchmark

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def bench() -> Any:
    return load_benchmark("drone_grasp")


def _part(bench: Any, path: Path, seed: int, trials: list[int], ok: set[int]) -> Path:
    """A part's result file as a run writes it, with only the fields the merge reads from a trial."""
    results = [{"trial": t, "success": t in ok, "cpu_s": 1.0, "grasp": "success",
                "stage": "done" if t in ok else "grasp"} for t in trials]
    bench._write(path, seed, max(trials) + 1, results)
    return path


def test_a_runs_first_part_is_the_same_trials_as_the_whole_runs(bench) -> None:
    """A run split by --trials K and --first K draws each trial as the whole run would."""
    assert bench.draw_trials(11, 20) == bench.draw_trials(11, 50)[:20]
    assert bench.draw_trials(11, 20) != bench.draw_trials(12, 20)


def test_merge_joins_one_seeds_parts_in_trial_order(bench, tmp_path: Path) -> None:
    a = _part(bench, tmp_path / "a.json", 5, list(range(0, 3)), ok={0, 2})
    b = _part(bench, tmp_path / "b.json", 5, list(range(3, 5)), ok={3, 4})
    out = tmp_path / "all.json"
    assert bench.main(["--merge", str(b), str(a), "--out", str(out)]) == 0
    merged = json.loads(out.read_text())
    assert [r["trial"] for r in merged["results"]] == [0, 1, 2, 3, 4]
    assert (merged["succeeded"], merged["trials"], merged["seed"]) == (4, 5, 5)
    assert [p["trials"] for p in merged["parts"]] == [[3, 4], [0, 1, 2]]


@pytest.mark.parametrize("case, why", [
    ("seeds", "different seeds"), ("gap", r"trials missing: \[2\]"),
    ("twice", "trial 1 is in more than one part"),
])
def test_merge_refuses_parts_that_are_not_one_run(bench, tmp_path: Path, case: str, why: str) -> None:
    a = _part(bench, tmp_path / "a.json", 5, [0, 1], ok={0})
    other = {"seeds": (6, [2, 3]), "gap": (5, [3, 4]), "twice": (5, [1, 2])}[case]
    b = _part(bench, tmp_path / "b.json", other[0], other[1], ok=set())
    with pytest.raises(SystemExit, match=why):
        bench.main(["--merge", str(a), str(b), "--out", str(tmp_path / "all.json")])
    assert not (tmp_path / "all.json").exists()


def test_first_outside_the_runs_trials_is_refused_with_the_range(bench, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        bench.main(["--trials", "10", "--first", "10", "--seed", "1"])
    assert exc.value.code == 2
    assert "--first must be in 0…9" in capsys.readouterr().err


def test_each_seed_and_part_of_a_run_has_its_own_result_file(bench) -> None:
    """Without --out, a second run (another seed, or another part of one) does not overwrite the
    first one's trials; --merge still writes the one drone_grasp.json."""
    assert bench.default_out(7) != bench.default_out(8)
    assert bench.default_out(7) != bench.default_out(7, first=25)
    assert bench.default_out(7).name == "drone_grasp_7.json"
    assert bench.default_out(7).parent == bench.RESULT.parent
