"""A second MAVLink endpoint (MAVProxy, QGroundControl) that watches the same vehicle through the link."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from spirob_fleet.drone.errors import LinkSetupError


class Forwarder:
    """Every vehicle message goes out to `url`; every message coming back is handed to `on_message`."""

    def __init__(self, url: str, on_message: Callable[[Any], None], source_system: int = 255) -> None:
        from pymavlink import mavutil

        self.url = url
        try:
            self.conn = mavutil.mavlink_connection(url, source_system=source_system, source_component=191)
        except Exception as exc:  # pymavlink raises bare exceptions for bad URLs and busy ports
            raise LinkSetupError(
                f"cannot open forward endpoint {url!r}: {exc}",
                call="Forwarder()",
                args=(url,),
                hint="use e.g. udpout:127.0.0.1:14551 and point QGC/MAVProxy there",
            ) from None
        self._on_message = on_message
        self._stop = threading.Event()
        self.forwarded = 0
        self.passed_through = 0
        self._thread = threading.Thread(target=self._run, name="mav-forward", daemon=True)
        self._thread.start()

    def write(self, buf: bytes) -> None:
        """Send raw bytes of one vehicle message to the watcher."""
        try:
            self.conn.write(buf)
            self.forwarded += 1
        except OSError:
            pass

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self.conn.recv_match(blocking=True, timeout=0.1)
            except OSError:
                continue
            if msg is None or msg.get_type() == "BAD_DATA":
                continue
            self.passed_through += 1
            self._on_message(msg)

    def close(self) -> None:
        """Stop the thread and close the endpoint."""
        self._stop.set()
        self._thread.join(timeout=1.0)
        self.conn.close()
