"""An emulator of DJI motors (GM6020, M2006 + C610) on a python-can bus, for tests and demos.

Each emulated motor drives a spool that winds a cable against an elastic load (the arm's elastic
layer: a spring with preload, plus damping and an optional external resistance for contact). A
thread at `rate_hz` drains command frames, integrates the dynamics with a fixed step and sends one
feedback frame per motor with the real encodings. Physics advances in fixed steps, so the same
commands give the same motion; the seed fixes the encoder offsets and the current noise.

Driver behaviour copied from the real ones: a command older than 100 ms drops to zero current,
current is clamped to the motor's range and fades to zero at the no-load speed (back EMF).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import can
import numpy as np

from spirob_fleet.backends.dji_protocol import (
    Feedback,
    command_slot,
    current_to_feedback_raw,
    decode_command,
    encode_feedback,
    feedback_id,
    raw_to_current,
    spec_of,
)
from spirob_fleet.backends.realtime import request_realtime
from spirob_fleet.drivetrain import Transmission
from spirob_fleet.motors import ENCODER_TICKS

TWO_PI = 2.0 * math.pi
COMMAND_TIMEOUT_S = 0.1
MotorKey = tuple[str, int]


@dataclass(frozen=True, slots=True)
class CableLoad:
    """The load one cable puts on its spool: tension = preload + stiffness · pulled-in length."""

    spool_radius_m: float = 0.015
    direction: int = 1
    preload_n: float = 3.0
    stiffness_n_m: float = 200.0
    damping_n_s_m: float = 2.0

    def tension_n(self, pulled_in_m: float, in_speed_m_s: float, resistance_n: float = 0.0) -> float:
        """The cable's tension at this pulled-in length and pull-in speed (0 while slack)."""
        tension = self.preload_n + self.stiffness_n_m * pulled_in_m
        if tension <= 0.0:
            return 0.0  # slack cable
        return max(0.0, tension + self.damping_n_s_m * in_speed_m_s) + resistance_n


@dataclass(frozen=True, slots=True)
class EmulatedMotor:
    """A snapshot of one emulated motor, in motor and cable units."""

    angle_rad: float
    speed_rad_s: float
    current_a: float
    length_m: float
    tension_n: float
    temperature_c: float


class _State:
    __slots__ = ("angle_rad", "cmd_current_a", "cmd_time_s", "current_a", "fb_id", "key", "load", "offset",
                 "resistance_n", "silent", "spec", "speed_rad_s", "temp_c", "tension_n", "transmission")

    def __init__(self, key: MotorKey, load: CableLoad, offset: int) -> None:
        self.key, self.spec, self.load, self.offset = key, spec_of(key[0]), load, offset
        self.transmission = Transmission(self.spec, load.spool_radius_m, load.direction)
        self.fb_id = feedback_id(*key)
        self.angle_rad = self.speed_rad_s = self.current_a = self.cmd_current_a = 0.0
        self.cmd_time_s = -math.inf
        self.resistance_n = 0.0
        self.silent = False
        self.temp_c = 30.0
        self.tension_n = 0.0

    def length_m(self) -> float:
        return self.transmission.length_m(self.angle_rad)


class MotorEmulator:
    """DJI motors with spools and elastic cables, answering on a python-can bus."""

    def __init__(self, channel: str, motors: Sequence[MotorKey], *, loads: Mapping[MotorKey, CableLoad]
                 | CableLoad | None = None, seed: int = 0, interface: str = "virtual",
                 rate_hz: float = 1000.0, current_noise_a: float = 0.005, start: bool = True) -> None:
        rng = np.random.default_rng(seed)
        self._rng = rng
        self._motors: dict[MotorKey, _State] = {}
        for key in motors:
            load = loads.get(key, CableLoad()) if isinstance(loads, Mapping) else (loads or CableLoad())
            self._motors[key] = _State(key, load, int(rng.integers(0, ENCODER_TICKS)))
        self._by_slot = {command_slot(*k): s for k, s in self._motors.items()}
        self._dt_s = 1.0 / rate_hz
        self._noise_a = current_noise_a
        self._time_s = 0.0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._frozen = threading.Event()
        # frames carry the emulated time they describe, so a burst after a late tick is spaced right
        extra = {"preserve_timestamps": True} if interface == "virtual" else {}
        self._bus = can.Bus(interface=interface, channel=channel, **extra)
        self._epoch_s = time.time()
        self.ignored_frames = 0
        self._thread: threading.Thread | None = None
        if start:
            self.start()

    # --- control from the test ------------------------------------------------------------------
    def start(self) -> None:
        """Run the emulator thread at its rate (real time)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="motor-emulator", daemon=True)
            self._thread.start()

    def close(self) -> None:
        """Stop the thread and leave the bus."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        self._bus.shutdown()

    def __enter__(self) -> MotorEmulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def freeze(self, frozen: bool = True) -> None:
        """Stop (or restart) emulated time: the motors hold still and send nothing, commands wait.

        For a host restart that the motors do not see move (quicker than the drivers' 100 ms command
        timeout, or spools that hold by themselves); the pending commands are taken when time runs on.
        """
        if frozen:
            self._frozen.set()
        else:
            self._frozen.clear()

    def set_silent(self, key: MotorKey, silent: bool = True) -> None:
        """Unplug (or plug back) one motor: no feedback and no command taken while silent."""
        with self._lock:
            self._motors[key].silent = silent

    def set_resistance(self, key: MotorKey, extra_tension_n: float) -> None:
        """An external force resisting pull-in on one cable (contact with an object), in N."""
        with self._lock:
            self._motors[key].resistance_n = max(0.0, extra_tension_n)

    def set_temperature(self, key: MotorKey, temp_c: float) -> None:
        """Heat (or cool) one motor's windings at once; it then relaxes toward 30 °C as it would."""
        with self._lock:
            self._motors[key].temp_c = temp_c

    def motor(self, key: MotorKey) -> EmulatedMotor:
        """The true state of one motor (what the backend should estimate)."""
        with self._lock:
            s = self._motors[key]
            return EmulatedMotor(s.angle_rad, s.speed_rad_s, s.current_a, s.length_m(), s.tension_n, s.temp_c)

    @property
    def time_s(self) -> float:
        """Emulated time since start."""
        return self._time_s

    # --- one step -------------------------------------------------------------------------------
    def tick(self, steps: int = 1) -> None:
        """Take the pending commands, integrate `steps` fixed steps, send each step's feedback frames."""
        while (msg := self._bus.recv(timeout=0.0)) is not None:
            self._on_command(msg)
        frames = []
        with self._lock:
            for _ in range(steps):  # one frame per motor per step, as the drivers' 1 kHz stream
                self._time_s += self._dt_s
                for s in self._motors.values():
                    self._integrate(s)
                stamp = self._epoch_s + self._time_s
                frames += [(s.fb_id, self._feedback(s), stamp) for s in self._motors.values() if not s.silent]
        for fid, data, stamp in frames:
            self._bus.send(can.Message(timestamp=stamp, arbitration_id=fid, data=data, is_extended_id=False))

    def _on_command(self, msg: can.Message) -> None:
        if msg.is_extended_id or len(msg.data) != 8:
            self.ignored_frames += 1
            return
        words = decode_command(msg.data)
        matched = False
        with self._lock:
            for slot, raw in enumerate(words):
                s = self._by_slot.get((msg.arbitration_id, slot))
                if s is not None and not s.silent:
                    s.cmd_current_a = raw_to_current(s.spec, raw)
                    s.cmd_time_s = self._time_s
                    matched = True
        if not matched:
            self.ignored_frames += 1

    def _integrate(self, s: _State) -> None:
        spec, load, dt = s.spec, s.load, self._dt_s
        fresh = not s.silent and self._time_s - s.cmd_time_s <= COMMAND_TIMEOUT_S
        current = max(-spec.max_current_a, min(spec.max_current_a, s.cmd_current_a)) if fresh else 0.0
        w_max = spec.max_speed_rpm * TWO_PI / 60.0
        if current * s.speed_rad_s > 0:  # back EMF: no torque left at the no-load speed
            current *= max(0.0, 1.0 - abs(s.speed_rad_s) / w_max)
        s.current_a = current
        t = s.transmission
        tension = load.tension_n(-s.length_m(), -t.speed_m_s(s.speed_rad_s), s.resistance_n)
        s.tension_n = tension
        drive = spec.torque_constant_nm_a * current - t.torque_nm(tension)
        w = s.speed_rad_s
        if w == 0.0 and abs(drive) <= spec.friction_nm:
            return  # stiction holds the spool
        direction = math.copysign(1.0, w if w != 0.0 else drive)
        w_new = w + (drive - direction * spec.friction_nm) / spec.rotor_inertia_kg_m2 * dt
        if w != 0.0 and w_new * w < 0.0:
            w_new = 0.0  # friction stops the spool, it does not reverse it
        s.speed_rad_s = w_new
        s.angle_rad += w_new * dt
        s.temp_c += dt * (0.05 * current * current - (s.temp_c - 30.0) / 300.0)

    def _feedback(self, s: _State) -> bytes:
        rotor_ticks = s.transmission.output_rad_to_rotor_ticks(s.angle_rad)
        angle = (round(rotor_ticks) + s.offset) % ENCODER_TICKS
        rpm = round(s.transmission.output_rad_s_to_rotor_rpm(s.speed_rad_s))
        noisy_a = s.current_a + (self._rng.normal(0.0, self._noise_a) if self._noise_a > 0 else 0.0)
        fb = Feedback(angle, max(-32768, min(32767, rpm)), current_to_feedback_raw(s.spec, noisy_a),
                      round(s.temp_c) if s.spec.reports_temperature else None)
        return encode_feedback(s.key[0], fb)

    def _run(self) -> None:
        request_realtime()  # it plays the motors' firmware, which no other work on the host delays
        next_s = time.monotonic()
        while not self._stop.is_set():
            if self._frozen.is_set():
                time.sleep(self._dt_s)
                next_s = time.monotonic()
                continue
            now = time.monotonic()
            behind = int((now - next_s) / self._dt_s) + 1
            self.tick(steps=max(1, min(behind, 20)))  # catch up a late tick, at most 20 ms at once
            next_s = max(next_s + behind * self._dt_s, now - 20 * self._dt_s)
            delay = next_s - time.monotonic()
            if delay > 0:
                time.sleep(delay)
