"""The mission over three hosts with the MuJoCo backend (the drone_arm simulation follows the drone
bridge's pose from its own host; planar_arm simulated on the arm host), recordings gathered."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.multihost.bed import Bed
from tests.multihost.conftest import running_bed

MISSIONS = Path(__file__).parent / "missions"


@pytest.fixture(scope="module")
def sim_bed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Bed]:
    with running_bed(Path(tmp_path_factory.mktemp("multihost_sim")), "sim") as b:
        yield b


def test_sim_mission_across_three_hosts(sim_bed: Bed) -> None:
    out = sim_bed.run("ops", *sim_bed.mission_argv(MISSIONS / "three_hosts.yaml"), timeout_s=180)
    assert out.returncode == 0, out.stdout + out.stderr
    run = sim_bed.latest_run()
    names = {p.name for p in run.glob("*.rrd")}
    assert {"mission.rrd", "agent-drone_arm.rrd", "agent-planar_arm.rrd", "agent-rigid_arm.rrd"} <= names
    info = sim_bed.run("ops", "cmd", "planar_arm", *sim_bed.net_args("ops"), "info")
    assert info.returncode == 0 and '"backend": "sim"' in info.stdout, info.stdout + info.stderr
