"""Helpers of the fleet tests: free ports, agent processes started and always stopped."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DEVICES = ROOT / "devices"


def free_tcp_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_agent(endpoint: str, device_file: Path | str, *extra: str) -> subprocess.Popen:
    """An agent process for a device file, connected to the router at `endpoint`."""
    # an open bench (the embedded test routers take no credentials; tests/security proves the secured one)
    cli = [sys.executable, "-m", "spirob_fleet.cli"]
    cmd = [*cli, "agent", str(device_file), "--connect", endpoint, "--insecure", *extra]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop_process(proc: subprocess.Popen, timeout_s: float = 5.0) -> None:
    """SIGTERM, then SIGKILL if it lingers; always reaped."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    if proc.stdout is not None:
        proc.stdout.close()
