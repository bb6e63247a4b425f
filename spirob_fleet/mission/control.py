"""Pause, resume and abort a running mission from another process, over Zenoh.

The engine's process serves `spirob/<fleet>/mission/control`; `spirob-fleet mission pause|resume|abort`
sends a query there and prints the answer.
"""

from __future__ import annotations

import json
from typing import Any

from spirob_fleet.errors import DeviceTimeout, SpirobError
from spirob_fleet.fleet.keys import FleetKeys

OPS = ("pause", "resume", "abort", "status")


class MissionControlServer:
    """Serves control queries for one engine on an open Zenoh session."""

    def __init__(self, session: Any, keys: FleetKeys, engine: Any) -> None:
        self.engine = engine
        self._queryable = session.declare_queryable(keys.mission_control, self._on_query)

    def _on_query(self, query: Any) -> None:
        try:
            request = json.loads(query.payload.to_bytes()) if query.payload is not None else {}
            op = request.get("op")
            if op == "pause":
                self.engine.pause()
            elif op == "resume":
                self.engine.resume()
            elif op == "abort":
                self.engine.abort(request.get("reason") or "aborted from the CLI")
            elif op != "status":
                raise ValueError(f"unknown op {op!r} (use one of: {', '.join(OPS)})")
            answer = {"ok": True, "mission": self.engine.spec.name, "state": self.engine.state}
            query.reply(query.key_expr, json.dumps(answer).encode())
        except (ValueError, SpirobError) as exc:
            query.reply_err(json.dumps({"ok": False, "message": str(exc)}).encode())

    def close(self) -> None:
        self._queryable.undeclare()


def send_control(
    session: Any, keys: FleetKeys, op: str, *, reason: str | None = None, timeout_s: float = 2.0
) -> dict[str, Any]:
    """Send one control op to the running mission; DeviceTimeout when no mission answers."""
    payload = json.dumps({"op": op, "reason": reason}).encode()
    for reply in session.get(keys.mission_control, payload=payload, timeout=timeout_s):
        if reply.ok is not None:
            return json.loads(reply.ok.payload.to_bytes())
        raise SpirobError(json.loads(reply.err.payload.to_bytes())["message"])
    raise DeviceTimeout(
        f"no mission is running in fleet {keys.fleet!r} (nothing answered in {timeout_s:g} s)",
        hint="start one with `spirob-fleet mission run missions/<x>.yaml`",
    )
