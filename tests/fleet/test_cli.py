"""The fleet CLI end to end: `up` starts a router and agents and stops them all on SIGTERM;
`status --once --json` and `cmd` talk to them; errors exit non-zero with the typed message."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time

from fleetproc import DEVICES, ROOT, free_tcp_port, stop_process

CLI = [sys.executable, "-m", "spirob_fleet.cli"]


def _run(*args: str, timeout_s: float = 30) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout_s, cwd=ROOT)


def test_up_status_cmd_and_clean_stop(tmp_path):
    """`up` is secure by default: it makes the fleet's credentials and ACL, its agents and the operator
    commands use them, and a session without them is refused."""
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    files = [str(DEVICES / "planar_arm.yaml"), str(DEVICES / "rigid_arm.yaml")]
    cfg = ("--config-dir", str(tmp_path / "config"))
    up = subprocess.Popen(
        [*CLI, "up", "--backend", "ideal", "--listen", endpoint, *cfg, "--only", *files],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=ROOT,
    )
    try:
        rows: list = []
        deadline = time.monotonic() + 40
        while time.monotonic() < deadline and len(rows) < 2:
            out = _run("status", "--once", "--json", "--connect", endpoint, *cfg)
            rows = json.loads(out.stdout.strip() or "[]") if out.returncode == 0 else []
        assert sorted(r["device"] for r in rows) == ["planar_arm", "rigid_arm"]
        assert {r["lifecycle"] for r in rows} == {"configured"}
        assert (tmp_path / "config" / "default" / "agent_planar_arm.json").stat().st_mode & 0o777 == 0o600
        refused = _run("status", "--once", "--connect", endpoint, "--insecure")
        assert refused.returncode == 2 and "WARNING: --insecure" in refused.stderr
        assert "cannot open a zenoh session" in refused.stderr and "Traceback" not in refused.stderr
        assert _run("cmd", "planar_arm", "--connect", endpoint, *cfg, "activate").returncode == 0
        bad = _run("cmd", "planar_arm", "--connect", endpoint, *cfg, "cable", "left", "position", "-9")
        assert bad.returncode == 2
        assert "outside [-0.25, 0.05] m" in bad.stderr and "hint:" in bad.stderr
        ghost = _run("cmd", "ghost", "--connect", endpoint, *cfg, "--timeout-s", "1", "info")
        assert ghost.returncode == 2 and "no device 'ghost'" in ghost.stderr
        assert _run("cmd", "all", "--connect", endpoint, *cfg, "estop", "cli test").returncode == 0
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            rows = json.loads(_run("status", "--once", "--json", "--connect", endpoint, *cfg).stdout or "[]")
            if rows and all(r["fault"] == "emergency stop: cli test" for r in rows):
                break
        assert {r["lifecycle"] for r in rows} == {"fault"}
        up.send_signal(signal.SIGTERM)
        out, _ = up.communicate(timeout=20)
        assert up.returncode == 0
        assert "agent planar_arm stopped" in out and "agent rigid_arm stopped" in out
        assert "credentials and ACL in" in out and "WARNING" not in out
    finally:
        stop_process(up)


def test_router_keeps_the_listen_of_its_network_file_and_insecure_says_so(tmp_path):
    port = free_tcp_port()
    net = tmp_path / "net.yaml"
    net.write_text(f"mode: router\nlisten: [tcp/127.0.0.1:{port}]\nconnect: []\n")
    router = subprocess.Popen([*CLI, "router", "--network", str(net), "--insecure"], stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, cwd=ROOT)
    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.2)
        else:
            raise AssertionError("the router does not listen where its network file says")
    finally:
        router.send_signal(signal.SIGTERM)
        out, _ = router.communicate(timeout=20)
    assert f"router listening on tcp/127.0.0.1:{port}" in out
    assert "WARNING: --insecure: no authentication" in out


def test_agent_with_a_bad_device_file_fails_clearly(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nkind: cable_group\ndesign: fig3_planar\ncables: []\n")
    out = _run("agent", str(bad), "--connect", "tcp/127.0.0.1:1")
    assert out.returncode == 2
    assert "bad.yaml" in out.stderr and "cables" in out.stderr
