"""A secured fleet router in this process (as `spirob-fleet up` runs it), for the security tests."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from spirob_fleet.fleet.acl import generate_acl, write_acl
from spirob_fleet.fleet.credentials import ensure_credentials, user_file
from spirob_fleet.fleet.network import FleetNetwork, ZenohMode, open_session
from tests.conftest import free_port

FLEET = "lab"


class SecureFleet:
    """A router with the fleet's generated users and ACL, and sessions opened as any user."""

    def __init__(self, base: Path, devices: list[tuple[str, str | None]]) -> None:
        self.base = base
        self.endpoint = f"tcp/127.0.0.1:{free_port()}"
        users = ensure_credentials(FLEET, [name for name, _ in devices], base)
        acl = write_acl(base / "acl.json5", generate_acl(FLEET, devices), source="test devices")
        self.router = open_session(FleetNetwork(fleet=FLEET, mode=ZenohMode.ROUTER, listen=(self.endpoint,),
                                                connect=(), users_file=str(users), acl_file=str(acl)))
        self.sessions: list[Any] = []

    def creds(self, user: str) -> str:
        """The credentials file of `user`."""
        return str(user_file(FLEET, user, self.base))

    def net(self, user: str | None) -> FleetNetwork:
        return FleetNetwork(fleet=FLEET, connect=(self.endpoint,),
                            credentials=None if user is None else self.creds(user))

    def session(self, user: str | None) -> Any:
        session = open_session(self.net(user))
        self.sessions.append(session)
        return session

    def close(self) -> None:
        for s in self.sessions:
            s.close()
        self.router.close()
