"""How a process joins the fleet's Zenoh network: a small config model turned into a `zenoh.Config`.

Endpoints are explicit (`tcp/127.0.0.1:7447` by default) and multicast scouting is off unless asked
for, so tests and single-host fleets never touch the LAN. The default topology is a router (the
embedded one of `spirob-fleet router` / `up`, or zenohd) with every agent and client connected to
it in `client` mode: with zenoh-python 1.10, two peers that reach each other only through a router
and listen on nothing do not exchange data, while clients always do. `open_session` is the one place a session
is opened; callers close it (`with open_session(net) as session:` or `try/finally`).
"""

from __future__ import annotations

import json
import re
from enum import StrEnum
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator

from spirob_fleet.errors import ConfigError

DEFAULT_ROUTER_ENDPOINT = "tcp/127.0.0.1:7447"
"""Where `spirob-fleet router` and `spirob-fleet up` listen, and where agents connect by default."""

_ENDPOINT = re.compile(r"^(tcp|udp|tls|quic|ws|unixsock-stream)/.+$")


class ZenohMode(StrEnum):
    """Zenoh's role for this process."""

    PEER = "peer"
    CLIENT = "client"
    ROUTER = "router"


class FleetNetwork(BaseModel):
    """The Zenoh side of a fleet: fleet name, role, endpoints, scouting."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    fleet: str = Field("default", pattern=r"^[a-z][a-z0-9_]*$")
    mode: ZenohMode = ZenohMode.CLIENT
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = (DEFAULT_ROUTER_ENDPOINT,)
    multicast_scouting: bool = False
    extra_json5: dict[str, Any] = Field(
        default_factory=dict,
        description="extra zenoh config entries by path, e.g. {'transport/auth/usrpwd/user': 'x'}",
    )

    @field_validator("listen", "connect")
    @classmethod
    def _endpoints(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        for endpoint in value:
            if not _ENDPOINT.match(endpoint):
                raise ValueError(f"{endpoint!r} is not a zenoh endpoint like 'tcp/127.0.0.1:7447'")
        return value

    def zenoh_config(self) -> Any:
        """The `zenoh.Config` for these settings."""
        import zenoh

        conf = zenoh.Config()
        conf.insert_json5("mode", json.dumps(self.mode.value))
        conf.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
        conf.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
        conf.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast_scouting))
        for path, value in self.extra_json5.items():
            conf.insert_json5(path, json.dumps(value))
        return conf


def open_session(network: FleetNetwork) -> Any:
    """Open a Zenoh session for `network`; a ConfigError with a hint if Zenoh refuses."""
    import zenoh

    try:
        return zenoh.open(network.zenoh_config())
    except zenoh.ZError as exc:
        hint = (
            "is a router running? start one with `spirob-fleet router` or use --mode peer"
            if network.mode is ZenohMode.CLIENT
            else "check that the listen port is free and the endpoints are valid"
        )
        raise ConfigError(f"cannot open a zenoh session ({network.mode.value}): {exc}", hint=hint) from None
