"""Zenoh session configuration for the drone processes: peer mode on explicit endpoints, no multicast."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any


def peer_config(listen: Sequence[str] = (), connect: Sequence[str] = (), mode: str = "peer") -> Any:
    """A zenoh.Config in `mode` that listens/connects only where told, with multicast scouting off."""
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return conf
