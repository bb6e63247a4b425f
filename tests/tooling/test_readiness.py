"""The fixtures' readiness waits: ready when the real sign appears, a named NotReady when it does not."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest

from tests.readiness import NotReady, log_contains, tcp_listening, wait_for


def test_a_listening_port_is_ready_and_a_closed_one_times_out_with_its_name() -> None:
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()
        endpoint = f"tcp/127.0.0.1:{server.getsockname()[1]}"
        assert wait_for(tcp_listening(endpoint), "a listener", timeout_s=5.0) < 5.0
    with pytest.raises(NotReady, match=r"the router on tcp/127\.0\.0\.1:\d+: not ready after 0\.2 s"):
        wait_for(tcp_listening(endpoint), f"the router on {endpoint}", timeout_s=0.2)


def test_a_process_that_exits_before_it_is_ready_says_so_with_its_log(tmp_path: Path) -> None:
    log = tmp_path / "p.log"
    with log.open("w") as out:
        proc = subprocess.Popen([sys.executable, "-c", "print('bind failed'); raise SystemExit(3)"],
                                stdout=out, stderr=subprocess.STDOUT)
    with pytest.raises(NotReady, match=r"(?s)exited with code 3 first.*bind failed"):
        wait_for(log_contains(log, "listening"), "the sim", timeout_s=30.0, proc=proc, log_path=log)
