"""The command operations an agent serves on `…/cmd`, each answered with an ack or a typed error.

Request: a JSON object `{"op": NAME, …arguments, "id": optional, echoed}`. Ack: `{"ok": true,
"device", "op", "id", "lifecycle", "result": {…}}`. Error (sent with `reply_err`): `{"ok": false,
"code", "message", "hint", "device", "op"}`, `code` being a key of `codec.FLEET_ERRORS`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from pydantic import ValidationError

from spirob_fleet.cable.models import CableCommand, GroupInfo, SafeAction
from spirob_fleet.errors import CommandError, DeviceFault, SpirobError
from spirob_fleet.fleet import codec
from spirob_fleet.fleet.events import Event

if TYPE_CHECKING:
    from spirob_fleet.fleet.agent import DeviceAgent

SCENE_OPS: dict[str, str] = {
    "add_object": "add_object",
    "remove_object": "remove_object",
    "object_poses": "object_poses",
    "body_points": "body_points",
    "contact_force": "contact_force_n",
    "catch_up": "catch_up",
}
"""Scene operations of simulated backends: op name → backend method (optional on a backend)."""

ALLOWED_IN_ESTOP = {
    "reset",
    "info",
    "state",
    "keepalive",
    "record",
    "record_stop",
    "safe",
    "deactivate",
    *SCENE_OPS,
}


def _jsonable(value: Any) -> Any:
    """Backend results as JSON (numpy arrays and tuples become lists, NaN becomes null)."""
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


class OpHandler:
    """Parses a command, runs it on the agent's backend under the agent's lock, builds the reply."""

    def __init__(self, agent: DeviceAgent) -> None:
        self.agent = agent
        self._table = {
            "activate": self._activate,
            "deactivate": self._deactivate,
            "reset": self._reset,
            "safe": self._safe,
            "cables": self._cables,
            "keepalive": self._keepalive,
            "info": self._info,
            "state": self._state,
            "contact_threshold": self._contact_threshold,
            "move": self._move,
            "record": self._record,
            "record_stop": self._record_stop,
        }

    @property
    def ops(self) -> list[str]:
        """Every op name this handler knows."""
        return sorted([*self._table, *SCENE_OPS])

    def handle(self, raw: bytes) -> tuple[bool, bytes, list[Event]]:
        """(ok, reply payload, events to publish) for one raw request."""
        agent = self.agent
        op = None
        events: list[Event] = []
        try:
            try:
                request = codec.decode_json(raw)
            except ValueError as exc:
                raise CommandError(
                    f"{agent.name}: a command is a JSON object, got {raw[:60]!r} ({exc})",
                    device=agent.name,
                    hint='send {"op": "info"} to see the ops',
                ) from None
            op = request.get("op")
            fn = self._table.get(op) if isinstance(op, str) else None
            if fn is None and op not in SCENE_OPS:
                raise CommandError(
                    f"{agent.name}: unknown op {op!r}", device=agent.name, hint="ops: " + ", ".join(self.ops)
                )
            with agent._lock:
                if agent.estop_reason is not None and op not in ALLOWED_IN_ESTOP:
                    raise DeviceFault(
                        f"{agent.name}: emergency stop ({agent.estop_reason}) is latched",
                        device=agent.name,
                        hint='send {"op": "reset"} once it is safe',
                    )
                result = fn(request, events) if fn is not None else self._scene(op, request)
                lifecycle = agent.backend.lifecycle.value
            ack = {
                "ok": True,
                "device": agent.name,
                "op": op,
                "id": request.get("id"),
                "lifecycle": lifecycle,
                "result": _jsonable(result or {}),
            }
            return True, codec.encode_json(ack), events
        except CommandError as exc:
            return False, codec.error_payload(exc, op), events
        except ValidationError as exc:
            err = CommandError(
                f"{agent.name}: bad {op} command: {exc.errors()[0]['msg']} "
                f"at {'.'.join(map(str, exc.errors()[0]['loc']))}",
                device=agent.name,
            )
            return False, codec.error_payload(err, op), events
        except (SpirobError, ValueError, TypeError, KeyError) as exc:
            text = exc.message if isinstance(exc, SpirobError) else str(exc)
            hint = exc.hint if isinstance(exc, SpirobError) else None
            err = CommandError(f"{agent.name}: {op} refused: {text}", device=agent.name, hint=hint)
            return False, codec.error_payload(err, op), events

    # --- lifecycle ---------------------------------------------------------------------------------
    def _activate(self, req: dict, events: list[Event]) -> dict:
        self.agent.backend.activate()
        return {}

    def _deactivate(self, req: dict, events: list[Event]) -> dict:
        self.agent.watchdog.disarm()
        self.agent.backend.deactivate()
        return {}

    def _reset(self, req: dict, events: list[Event]) -> dict:
        agent = self.agent
        if agent.estop_reason is not None:
            events.append(
                Event(
                    "estop_cleared",
                    f"emergency stop cleared ({agent.estop_reason})",
                    {"reason": agent.estop_reason},
                )
            )
            agent.estop_reason = None
        agent.backend.reset_fault()
        return {}

    def _safe(self, req: dict, events: list[Event]) -> dict:
        action = req.get("action")
        self.agent.watchdog.disarm()
        self.agent.backend.make_safe(SafeAction(action) if action else None)
        return {"action": action or self.agent.config.safe_action.value}

    # --- driving -----------------------------------------------------------------------------------
    def _cables(self, req: dict, events: list[Event]) -> dict:
        agent = self.agent
        self._need_group("cables")
        raw = req.get("commands")
        if not isinstance(raw, list) or not raw:
            raise CommandError(
                f"{agent.name}: 'cables' needs a non-empty list under 'commands'",
                device=agent.name,
                hint='e.g. {"op": "cables", "commands": [{"cable": "left", "mode": "speed", '
                '"setpoint": -0.01}]}',
            )
        commands = [CableCommand.model_validate(c) for c in raw]
        agent.backend.command(commands)
        now = agent.now_s()
        agent.watchdog.arm(now)
        return {"watchdog_s": agent.watchdog.timeout_s}

    def _move(self, req: dict, events: list[Event]) -> dict:
        agent = self.agent
        if not hasattr(agent.backend, "move_to"):
            raise codec.NotSupported(
                f"{agent.name} is not a pose mount; it has no 'move'",
                device=agent.name,
                hint="send 'cables' commands to a cable group",
            )
        if "position_m" not in req:
            raise CommandError(f"{agent.name}: 'move' needs position_m [x, y, z]", device=agent.name)
        duration = agent.backend.move_to(req["position_m"], req.get("quat_wxyz"), req.get("speed_m_s"))
        agent.watchdog.arm(agent.now_s())
        return {"duration_s": duration}

    def _keepalive(self, req: dict, events: list[Event]) -> dict:
        agent = self.agent
        agent.watchdog.feed(agent.now_s())
        return {"armed": agent.watchdog.armed, "sim_lag_s": agent.lag_s()}

    def _contact_threshold(self, req: dict, events: list[Event]) -> dict:
        agent = self.agent
        self._need_group("contact_threshold")
        current = req.get("current_a")
        if current is not None and not (isinstance(current, int | float) and current > 0):
            raise CommandError(
                f"{agent.name}: current_a must be > 0 A or null, got {current!r}", device=agent.name
            )
        try:
            agent.detector.set_contact_threshold(current, req.get("cable"))
        except KeyError as exc:
            raise CommandError(str(exc.args[0]), device=agent.name) from None
        return {"contact_threshold_a": agent.detector.contact_threshold_a}

    # --- reading -----------------------------------------------------------------------------------
    def _info(self, req: dict, events: list[Event]) -> dict:
        agent = self.agent
        cfg = agent.config
        info = agent.backend.info
        out = {
            "device": agent.name,
            "kind": cfg.kind.value,
            "design": cfg.design,
            "backend": cfg.backend,
            "read_only": cfg.read_only,
            "safe_action": cfg.safe_action.value,
            "watchdog_s": cfg.watchdog_s,
            "telemetry_hz": agent._hz,
            "mount": cfg.mount,
            "ops": self.ops,
            "scene_ops": [op for op, m in SCENE_OPS.items() if hasattr(agent.backend, m)],
            "follows_mount": bool(cfg.mount and hasattr(agent.backend, "set_mount_pose")),
        }
        if isinstance(info, GroupInfo):
            out["cables"] = [{"name": c.name, **c.limits.model_dump()} for c in info.cables]
        else:
            out["workspace_min_m"] = list(info.workspace_min_m)
            out["workspace_max_m"] = list(info.workspace_max_m)
            out["max_speed_m_s"] = info.max_speed_m_s
        return out

    def _state(self, req: dict, events: list[Event]) -> dict:
        state = self.agent.latest
        out = codec.state_to_dict(state) if self.agent.is_group else state.to_dict()
        lag = self.agent.lag_s()
        if lag is not None:
            out["sim_lag_s"] = lag
            out["sim_skipped_s"] = float(getattr(self.agent.backend, "skipped_s", 0.0))
        return out

    # --- recording and scene -----------------------------------------------------------------------
    def _record(self, req: dict, events: list[Event]) -> dict:
        agent = self.agent
        if agent.recorder_factory is None:
            raise codec.NotSupported(
                f"{agent.name}: this agent was started without a recorder",
                device=agent.name,
                hint="start the agent with recording enabled",
            )
        run_dir, recording_id = req.get("run_dir"), req.get("recording_id")
        if not isinstance(run_dir, str) or not isinstance(recording_id, str):
            raise CommandError(
                f"{agent.name}: 'record' needs run_dir and recording_id strings", device=agent.name
            )
        if agent.recorder is not None:
            agent.recorder.close()
        agent.recorder = agent.recorder_factory(run_dir, recording_id, agent.backend.info)
        return {"run_dir": run_dir, "recording_id": recording_id}

    def _record_stop(self, req: dict, events: list[Event]) -> dict:
        agent = self.agent
        only = req.get("recording_id")  # `logs pull` closes a run's recording, never a newer one
        if only is not None and getattr(agent.recorder, "recording_id", None) != only:
            return {"was_recording": False}
        recorder, agent.recorder = agent.recorder, None
        if recorder is not None:
            recorder.close()
        return {"was_recording": recorder is not None}

    def _scene(self, op: str, req: dict) -> Any:
        agent = self.agent
        method = getattr(agent.backend, SCENE_OPS[op], None)
        if method is None:
            raise codec.NotSupported(
                f"{agent.name}: backend {agent.config.backend!r} has no {op!r}",
                device=agent.name,
                hint="scene operations need the simulated backend (sim)",
            )
        if op == "add_object":
            spec = req.get("spec")
            if not isinstance(spec, dict):
                raise CommandError(f"{agent.name}: 'add_object' needs a 'spec' object", device=agent.name)
            return {"name": method(spec)}
        if op in ("remove_object", "contact_force"):
            name = req.get("name")
            if not isinstance(name, str):
                raise CommandError(f"{agent.name}: {op!r} needs an object 'name'", device=agent.name)
            out = method(name)
            return {"name": name} if op == "remove_object" else {"name": name, "force_n": out}
        if op == "catch_up":
            return {"dropped_lag_s": method()}
        return {"value": method()}

    def _need_group(self, op: str) -> None:
        agent = self.agent
        if not agent.is_group:
            raise codec.NotSupported(
                f"{agent.name} is a pose mount; it has no {op!r}",
                device=agent.name,
                hint="send 'move' to a pose mount",
            )
