"""UDP transport of the built-in vehicle: many ground stations at once, each with its own parser.

`udpin:HOST:PORT` binds and answers every peer that sent a valid (and, with signing, correctly
signed) packet; `udpout:HOST:PORT` sends to a listening GCS (as ArduPilot SITL does to 14550).
"""

from __future__ import annotations

import contextlib
import os
import socket
from collections.abc import Iterator
from typing import Any

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from spirob_fleet.errors import ConfigError

MAX_PEERS = 8


def parse_udp_url(url: str) -> tuple[str, str, int]:
    """('udpin'|'udpout', host, port) from a URL; ConfigError on anything else."""
    parts = url.split(":")
    if len(parts) != 3 or parts[0] not in ("udp", "udpin", "udpout") or not parts[2].isdigit():
        raise ConfigError(
            f"vehicle sim address {url!r} is not udpin:HOST:PORT or udpout:HOST:PORT",
            hint="e.g. --listen udpin:127.0.0.1:14560",
        )
    kind = "udpin" if parts[0] == "udp" else parts[0]
    return kind, parts[1], int(parts[2])


class SimTransport:
    """Non-blocking UDP socket plus one MAVLink parser per peer; `send` goes to every accepted peer."""

    def __init__(
        self, url: str, signing_key: bytes | None, system_id: int = 1, component_id: int = 1
    ) -> None:
        self.kind, host, port = parse_udp_url(url)
        self.signing_key = signing_key
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            if self.kind == "udpin":
                self.sock.bind((host, port))
                self.peers: dict[tuple[str, int], Any] = {}
            else:
                self.sock.bind(("0.0.0.0" if host != "127.0.0.1" else "127.0.0.1", 0))
                self.peers = {(host, port): self._parser()}
        except OSError as exc:
            self.sock.close()
            raise ConfigError(
                f"vehicle sim cannot bind {url}: {exc.strerror}",
                hint="is another vehicle (or SITL) already using that port?",
            ) from None
        self.sock.setblocking(False)
        self.mav = mavlink.MAVLink(self, srcSystem=system_id, srcComponent=component_id)  # writes via write()
        if signing_key is not None:
            self._setup_signing(self.mav)
        self.rejected = 0
        self.accepted = 0

    def _setup_signing(self, mav: Any) -> None:
        mav.signing.secret_key = self.signing_key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = 1
        mav.signing.timestamp = _signing_now()

    def _parser(self) -> Any:
        p = mavlink.MAVLink(None)
        p.robust_parsing = True
        if self.signing_key is not None:
            self._setup_signing(p)
            p.signing.sign_outgoing = False
        return p

    def receive(self) -> Iterator[Any]:
        """Every message waiting on the socket (rejected and bad ones are counted, not yielded)."""
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # ICMP unreachable from a departed peer
                continue
            parser = self.peers.get(addr)
            new = parser is None
            if new:
                parser = self._parser()
            try:
                msgs = parser.parse_buffer(data) or []
            except mavlink.MAVError:
                msgs = []
            for m in msgs:
                if m.get_type() == "BAD_DATA":
                    self.rejected += 1
                    continue
                self.accepted += 1
                if new:
                    if len(self.peers) >= MAX_PEERS:
                        self.peers.pop(next(iter(self.peers)))
                    self.peers[addr] = parser
                    new = False
                yield m

    def write(self, buf: bytes) -> None:
        """Send one packed message to every peer (`self.mav.<msg>_send(...)` calls this)."""
        for addr in list(self.peers):
            with contextlib.suppress(OSError):
                self.sock.sendto(buf, addr)

    def close(self) -> None:
        """Close the socket."""
        self.sock.close()


def _signing_now() -> int:
    """MAVLink signing timestamp: 10 µs units since 2015-01-01."""
    import time

    return int((time.time() - 1420070400) * 100_000)
