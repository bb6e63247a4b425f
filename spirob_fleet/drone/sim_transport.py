"""Transport of the built-in vehicle: many ground stations at once, each with its own parser.

`udpin:HOST:PORT` binds and answers every peer that sent a valid (and, with signing, correctly
signed) packet; `udpout:HOST:PORT` sends to a listening GCS (as ArduPilot SITL does to 14550);
`tcpin:HOST:PORT` accepts TCP clients (as SITL's serial0 on 5760; a link uses `tcp:HOST:PORT`).
"""

from __future__ import annotations

import contextlib
import os
import socket
import time
from collections.abc import Iterator
from typing import Any

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from spirob_fleet.errors import ConfigError

MAX_PEERS = 8
KINDS = ("udp", "udpin", "udpout", "tcpin")


def parse_sim_url(url: str) -> tuple[str, str, int]:
    """('udpin'|'udpout'|'tcpin'|'pty', host, port) from a URL; ConfigError on anything else."""
    if url == "pty":
        return "pty", "", 0
    parts = url.split(":")
    if len(parts) != 3 or parts[0] not in KINDS or not parts[2].isdigit():
        raise ConfigError(
            f"vehicle sim address {url!r} is not udpin:HOST:PORT, udpout:HOST:PORT, tcpin:HOST:PORT or pty",
            hint="e.g. --listen udpin:127.0.0.1:14560",
        )
    kind = "udpin" if parts[0] == "udp" else parts[0]
    return kind, parts[1], int(parts[2])


class SimTransport:
    """Non-blocking sockets plus one MAVLink parser per peer; `write` goes to every accepted peer."""

    def __init__(
        self, url: str, signing_key: bytes | None, system_id: int = 1, component_id: int = 1
    ) -> None:
        self.kind, host, port = parse_sim_url(url)
        self.signing_key = signing_key
        self.peers: dict[Any, Any] = {}  # UDP address, TCP socket or "pty" → its parser
        self.accepted_peers: set[Any] = set()
        self.serial_device: str | None = None
        self.rejected = 0
        self.accepted = 0
        self.new_peers = 0
        if self.kind == "pty":
            self._open_pty()
            return
        kind = socket.SOCK_STREAM if self.kind == "tcpin" else socket.SOCK_DGRAM
        self.sock = socket.socket(socket.AF_INET, kind)
        try:
            if self.kind == "udpout":
                self.sock.bind(("127.0.0.1" if host == "127.0.0.1" else "0.0.0.0", 0))
                self.peers[(host, port)] = self._parser()
                self.accepted_peers.add((host, port))
            else:
                if kind == socket.SOCK_STREAM:
                    self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                self.sock.bind((host, port))
                if self.kind == "tcpin":
                    self.sock.listen(MAX_PEERS)
        except OSError as exc:
            self.sock.close()
            raise ConfigError(
                f"vehicle sim cannot bind {url}: {exc.strerror}",
                hint="is another vehicle (or SITL) already using that port?",
            ) from None
        self.sock.setblocking(False)
        self._make_encoder(system_id, component_id)

    def _make_encoder(self, system_id: int = 1, component_id: int = 1) -> None:
        self.mav = mavlink.MAVLink(self, srcSystem=system_id, srcComponent=component_id)  # writes via write()
        if self.signing_key is not None:
            self._setup_signing(self.mav)

    def _open_pty(self) -> None:
        """A pseudo-terminal: the link opens `serial_device` as it would a USB autopilot (/dev/ttyACM0)."""
        import pty
        import tty

        self.master_fd, slave_fd = pty.openpty()
        tty.setraw(slave_fd)
        self._slave_fd = slave_fd  # kept open so the master never sees a hang-up between link sessions
        self.serial_device = os.ttyname(slave_fd)
        os.set_blocking(self.master_fd, False)
        self.sock = None  # type: ignore[assignment]
        self.peers["pty"] = self._parser()
        self.accepted_peers.add("pty")
        self._make_encoder()

    def _setup_signing(self, mav: Any) -> None:
        mav.signing.secret_key = self.signing_key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = 1
        mav.signing.timestamp = int((time.time() - 1420070400) * 100_000)  # 10 µs units since 2015

    def _parser(self) -> Any:
        p = mavlink.MAVLink(None)
        p.robust_parsing = True
        if self.signing_key is not None:
            self._setup_signing(p)
            p.signing.sign_outgoing = False
        return p

    def receive(self) -> Iterator[Any]:
        """Every message waiting (rejected and bad ones are counted, not yielded)."""
        if self.kind == "tcpin":
            yield from self._receive_tcp()
            return
        if self.kind == "pty":
            while True:
                try:
                    data = os.read(self.master_fd, 65535)
                except (BlockingIOError, InterruptedError, OSError):
                    return
                if not data:
                    return
                yield from self._parse("pty", data)
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # ICMP unreachable from a departed peer
                continue
            yield from self._parse(addr, data)

    def _receive_tcp(self) -> Iterator[Any]:
        with contextlib.suppress(BlockingIOError, InterruptedError):
            while len(self.peers) < MAX_PEERS:
                client, _ = self.sock.accept()
                client.setblocking(False)
                self.peers[client] = self._parser()
        for client in list(self.peers):
            try:
                data = client.recv(65535)
            except (BlockingIOError, InterruptedError):
                continue
            except OSError:
                data = b""
            if not data:  # closed by the client
                self._drop(client)
                continue
            yield from self._parse(client, data)

    def _drop(self, peer: Any) -> None:
        self.peers.pop(peer, None)
        self.accepted_peers.discard(peer)
        if isinstance(peer, socket.socket):
            peer.close()

    def _parse(self, peer: Any, data: bytes) -> Iterator[Any]:
        parser = self.peers.get(peer)
        if parser is None:
            parser = self.peers[peer] = self._parser()
            if len(self.peers) > 4 * MAX_PEERS:  # forget the oldest, never-accepted ones first
                unproven = [p for p in self.peers if p not in self.accepted_peers and p != peer]
                self._drop((unproven or [p for p in self.peers if p != peer])[0])
        try:
            msgs = parser.parse_buffer(data) or []
        except mavlink.MAVError:
            msgs = []
        for m in msgs:
            if m.get_type() == "BAD_DATA":
                self.rejected += 1
                continue
            self.accepted += 1
            if peer not in self.accepted_peers:
                self.accepted_peers.add(peer)  # answered only once it sent something valid (and signed)
                self.new_peers += 1
            yield m

    def write(self, buf: bytes) -> None:
        """Send one packed message to every accepted peer (`self.mav.<msg>_send(...)` calls this)."""
        if self.kind == "pty":
            with contextlib.suppress(OSError):  # BlockingIOError: nobody reads, the buffer is full
                os.write(self.master_fd, buf)
            return
        for peer in list(self.accepted_peers):
            try:
                if isinstance(peer, socket.socket):
                    peer.send(buf)
                else:
                    self.sock.sendto(buf, peer)
            except (BlockingIOError, InterruptedError):
                pass  # a slow TCP reader loses this message, like a full radio buffer
            except OSError:
                if isinstance(peer, socket.socket):
                    self._drop(peer)

    def close(self) -> None:
        """Close every socket (or the pty)."""
        if self.kind == "pty":
            os.close(self.master_fd)
            os.close(self._slave_fd)
            return
        for peer in list(self.peers):
            if isinstance(peer, socket.socket):
                peer.close()
        self.sock.close()
