"""The Zenoh access-control list of a fleet, generated from its device list (for the router).

Deny by default. The router judges each message by who sent it (`ingress`) or who it goes to
(`egress`), the subject being the Zenoh user of the session (usrpwd, see fleet/credentials.py):

- `agent_<device>` may publish only its own device's `state`, `event`, `pose` (and, if it hangs from a
  mount, that mount's `payload`), hold only its own `alive` token, and declare and answer only its
  own `cmd`; it hears the fleet's `estop`, its mount's `pose` and its own `payload`. It cannot
  command, e-stop or impersonate anything.
- `operator` may read everything of the fleet (telemetry, events, poses, liveliness), query any
  device's `cmd`, put `estop`, and serve and query `mission/control`. It cannot publish telemetry,
  hold a liveliness token or answer a `cmd`: it cannot impersonate a device.

`spirob-fleet acl` writes it (deploy/acl.json5 is the one for devices/); `up` and `router` apply it.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from spirob_fleet.fleet.credentials import OPERATOR_USER, agent_user
from spirob_fleet.fleet.keys import FleetKeys


def _rule(rule_id: str, messages: list[str], flow: str, keys: list[str]) -> dict[str, Any]:
    return {"id": rule_id, "messages": messages, "flows": [flow], "permission": "allow", "key_exprs": keys}


def generate_acl(fleet: str, devices: Iterable[tuple[str, str | None]]) -> dict[str, Any]:
    """The `access_control` block for `fleet` and its devices, given as (name, mount or None)."""
    k = FleetKeys(fleet)
    everything = f"{k.prefix}/**"
    rules: list[dict[str, Any]] = [
        _rule("operator_reads", ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"],
              "ingress", [everything]),
        _rule("operator_hears", ["put", "delete", "liveliness_token", "reply"], "egress", [everything]),
        _rule("operator_commands", ["query"], "ingress", [k.all("cmd")]),
        _rule("operator_estop", ["put"], "ingress", [k.estop]),
        _rule("operator_mission_control", ["declare_queryable", "query", "reply"], "ingress",
              [k.mission_control]),
        _rule("operator_mission_control_out", ["query", "reply"], "egress", [k.mission_control]),
        # each host's `logs serve` (an operator process there) and the mission host's `logs pull`
        _rule("operator_logs", ["declare_queryable", "query", "reply"], "ingress", [k.all_logs("**")]),
        _rule("operator_logs_out", ["declare_queryable", "query", "reply"], "egress", [k.all_logs("**")]),
        # declarations the router passes on, so that publishers and queriers know where to send
        _rule("operator_learns_queryables", ["declare_queryable"], "egress",
              [k.all("cmd"), k.mission_control]),
        _rule("operator_learns_subscribers", ["declare_subscriber"], "egress", [k.estop]),
    ]
    subjects: list[dict[str, Any]] = [{"id": "operators", "usernames": [OPERATOR_USER]}]
    policies: list[dict[str, Any]] = [
        {"id": "operators", "subjects": ["operators"], "rules": [r["id"] for r in rules]}]
    for name, mount in sorted(devices, key=lambda d: d[0]):
        own = [k.state(name), k.event(name), k.pose(name)]
        if mount:
            own.append(k.device(mount, "payload"))
        heard = [k.estop, k.device(name, "payload")] + ([k.pose(mount)] if mount else [])
        mine = [
            _rule(f"{name}_publishes", ["put"], "ingress", own),
            _rule(f"{name}_alive", ["liveliness_token"], "ingress", [k.alive(name)]),
            _rule(f"{name}_serves", ["declare_queryable", "reply"], "ingress", [k.cmd(name)]),
            _rule(f"{name}_is_queried", ["query"], "egress", [k.cmd(name)]),
            _rule(f"{name}_subscribes", ["declare_subscriber"], "ingress", heard),
            _rule(f"{name}_hears", ["put"], "egress", heard),
            # an operator's subscriber is declared on a wildcard (`…/*/state`), and a rule's key must
            # include the declared one: who listens is no secret, what may be sent is ruled above
            _rule(f"{name}_learns_subscribers", ["declare_subscriber"], "egress", [everything]),
        ]
        rules += mine
        subject = f"agent_{name}"
        subjects.append({"id": subject, "usernames": [agent_user(name)]})
        policies.append({"id": subject, "subjects": [subject], "rules": [r["id"] for r in mine]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}


def write_acl(path: str | Path, acl: dict[str, Any], *, source: str) -> Path:
    """Write the block as JSON5 (the router's `access_control`), with a header saying where it came from."""
    path = Path(path)
    header = (
        f"// spirob-fleet access control, generated from {source} (do not edit: regenerate it with\n"
        "// `spirob-fleet acl`). Merge it as `access_control` into a zenohd config, or let\n"
        "// `spirob-fleet up` / `router` apply it.\n"
        "// Agents publish only their own keys and answer only their own `cmd`; operators read everything,\n"
        "// query `cmd`, put `estop` and use `mission/control`; nobody else may do anything.\n"
    )
    path.write_text(header + json.dumps(acl, indent=2) + "\n")
    return path
