"""Fixtures wait for what they start to be ready, within a bound, instead of sleeping a fixed time.

A fixed sleep is too short on a loaded machine and too long on an idle one (issue 12: a fixture that slept
0.5 s after starting its router failed once under load with "Unable to connect"). Each wait polls a real
sign of readiness — a listening port, a line the process prints when it is up — and on a timeout raises
`NotReady`, naming what it waited for, with the tail of the process's log when there is one.
"""

from __future__ import annotations

import socket
import subprocess
import time
from collections.abc import Callable
from pathlib import Path


class NotReady(TimeoutError):
    """What a fixture started did not become ready within its bound (or exited first)."""


def _tail(log_path: Path | None, lines: int = 20) -> str:
    if log_path is None or not log_path.exists():
        return ""
    text = log_path.read_text(encoding="utf-8", errors="replace").splitlines()[-lines:]
    return "\n  log: " + "\n  log: ".join(text) if text else ""


def wait_for(ready: Callable[[], bool], what: str, timeout_s: float = 30.0, *,
             proc: subprocess.Popen | None = None, log_path: Path | None = None,
             poll_s: float = 0.02) -> float:
    """Poll `ready` until it is true; return the seconds it took. NotReady on timeout or if `proc` exits."""
    t0 = time.monotonic()
    deadline = t0 + timeout_s
    while not ready():
        if proc is not None and proc.poll() is not None:
            raise NotReady(f"{what}: the process exited with code {proc.returncode} first{_tail(log_path)}")
        if time.monotonic() > deadline:
            raise NotReady(f"{what}: not ready after {timeout_s:g} s{_tail(log_path)}")
        time.sleep(poll_s)
    return time.monotonic() - t0


def tcp_listening(endpoint: str) -> Callable[[], bool]:
    """A readiness check: something accepts TCP connections at a Zenoh endpoint (`tcp/HOST:PORT`)."""
    host, _, port = endpoint.removeprefix("tcp/").rpartition(":")

    def ready() -> bool:
        try:
            with socket.create_connection((host, int(port)), timeout=0.5):
                return True
        except OSError:
            return False

    return ready


def log_contains(log_path: Path, text: str) -> Callable[[], bool]:
    """A readiness check: a process's log has printed `text` (its own 'I am up' line)."""
    return lambda: log_path.exists() and text in log_path.read_text(encoding="utf-8", errors="replace")
