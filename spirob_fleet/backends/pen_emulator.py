"""An emulator of the pen-handle micro gripper: writes the `pen_serial` protocol on a pseudo-terminal.

`PenEmulator().port` is a path pyserial can open like the real /dev/ttyACM0. A thread sends a
hello line at start and every second and samples at `rate_hz`; the test moves the sliders, makes
the stream go silent or writes raw garbage, or gives a `motion` (a hand moving the sliders).
Slider jitter comes from the seed.
"""

from __future__ import annotations

import math
import os
import threading
import time
import tty
from collections.abc import Callable, Sequence

import numpy as np

from spirob_fleet.backends.pen_serial import PROTOCOL_VERSION, Hello, Sample, format_line


def squeeze_motion(n_sliders: int, travel_mm: float = 4.0,
                   period_s: float = 5.0) -> Callable[[float], list[float]]:
    """A hand squeezing the sliders in turn: each goes 0 → travel_mm → 0 once per period."""

    def motion(t_s: float) -> list[float]:
        return [travel_mm * 0.5 * (1 - math.cos(2 * math.pi * t_s / period_s + k * math.pi))
                for k in range(n_sliders)]

    return motion


class PenEmulator:
    """The gripper's firmware on a pty: hello, then `P` samples of its sliders."""

    def __init__(self, n_sliders: int = 2, *, rate_hz: float = 100.0, jitter_mm: float = 0.0, seed: int = 0,
                 version: int = PROTOCOL_VERSION, motion: Callable[[float], Sequence[float]] | None = None,
                 start: bool = True) -> None:
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no line-end translation: a USB CDC port behaves so
        os.set_blocking(self._master, False)
        self.port = os.ttyname(self._slave)
        self._n, self._period_s, self._jitter_mm, self._version = n_sliders, 1.0 / rate_hz, jitter_mm, version
        self._rng = np.random.default_rng(seed)
        self._sliders_mm = [0.0] * n_sliders
        self._motion = motion  # a hand: slider travels (mm) at t s after start
        self._silent = False
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._seq = 0
        self._t0 = time.monotonic()
        self.dropped_bytes = 0
        self._thread: threading.Thread | None = None
        if start:
            self.start()

    def start(self) -> None:
        """Start sending (hello first)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="pen-emulator", daemon=True)
            self._thread.start()

    def close(self) -> None:
        """Stop and close the pty."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        os.close(self._master)
        os.close(self._slave)

    def __enter__(self) -> PenEmulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def set_sliders(self, sliders_mm: Sequence[float]) -> None:
        """Move the sliders (mm from rest)."""
        if len(sliders_mm) != self._n:
            raise ValueError(f"the emulated pen has {self._n} sliders, got {len(sliders_mm)} positions")
        with self._lock:
            self._sliders_mm = [float(s) for s in sliders_mm]

    def set_silent(self, silent: bool = True) -> None:
        """Stop (or resume) sending, as a pen whose firmware hangs."""
        with self._lock:
            self._silent = silent

    def write_raw(self, data: bytes) -> None:
        """Put bytes on the line as they are (garbage, a foreign hello)."""
        with self._lock:
            self._write(data)

    def sample(self) -> bytes:
        """Send one sample now and return it (also used by the thread)."""
        with self._lock:
            jitter = np.zeros(self._n)
            if self._jitter_mm > 0:
                jitter = self._rng.normal(0.0, self._jitter_mm, self._n)
            t_s = time.monotonic() - self._t0
            if self._motion is not None:
                self._sliders_mm = [float(v) for v in self._motion(t_s)]
            t_ms = int(t_s * 1000) & 0xFFFFFFFF
            sliders = tuple(s + float(j) for s, j in zip(self._sliders_mm, jitter, strict=True))
            msg = Sample(self._seq, t_ms, sliders)
            self._seq = (self._seq + 1) & 0xFFFF
            line = format_line(msg)
            if not self._silent:
                self._write(line)
            return line

    def _write(self, data: bytes) -> None:
        try:
            os.write(self._master, data)
        except BlockingIOError:
            self.dropped_bytes += len(data)  # nobody reads: a UART would overrun too

    def _run(self) -> None:
        next_s = time.monotonic()
        next_hello_s = next_s
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hello_s:
                with self._lock:
                    if not self._silent:
                        self._write(format_line(Hello(self._version, self._n)))
                next_hello_s = now + 1.0
            self.sample()
            next_s = max(next_s + self._period_s, now)
            self._stop.wait(max(0.0, next_s - time.monotonic()))
