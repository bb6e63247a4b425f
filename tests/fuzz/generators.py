"""Seeded generators of hostile inputs: command payloads for every agent op, and mission files.

Each payload starts from a valid request of its op (random values over the field's whole range)
and is then, most of the time, broken in one of many ways: a field dropped, added, or given a
hostile value (NaN, ±inf, huge ints, booleans, deep nesting, long or odd strings, wrong types), the
JSON itself truncated, duplicated-key, deeply nested, oversized or replaced by random bytes.
Used by tests/fuzz (a small count) and benchmarks/fuzz.py (the full count). The same seed gives the
same inputs.
"""

from __future__ import annotations

import json
import random
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from spirob_fleet.fleet.requests import OPS

NASTY: list[Any] = [
    float("nan"), float("inf"), float("-inf"), 10**300, -(10**300), 2**64, -1, 0, 1e-320, 1e308,
    True, False, None, "", "x" * 300, "é" * 200, "\u0000", "\ud800", "${item}", "../../etc/passwd",
    "/tmp", [], {}, [[[[[[[[[[[[1]]]]]]]]]]]], {"a": {"b": {"c": {"d": {"e": {"f": {"g": {}}}}}}}},
    list(range(70)), [1, 2], [1.0, 2.0, 3.0, 4.0], "left", "speed", "hold", 3.5, -3.5,
]
"""Values no field should take, or should take only where they fit."""

CABLES = ["left", "right", 0, 1]
MODES = ["position", "speed", "force", "relaxed"]
OBJECT_KINDS = ["cylinder", "sphere", "box", "egg", "tree", "pot", "barrel"]


def _valid(op: str, rng: random.Random, lease: str | None) -> dict[str, Any]:
    """A request of `op` that the model accepts (the device may still refuse it: limits, state)."""
    req: dict[str, Any] = {"op": op}
    if rng.random() < 0.5:
        req["id"] = rng.choice([rng.randint(-(2**40), 2**40), f"req-{rng.randint(0, 999)}"])
    if lease is not None:
        req["lease"] = lease
    u = rng.uniform
    if op == "safe" and rng.random() < 0.7:
        req["action"] = rng.choice(["hold", "relax"])
    elif op == "cables":
        req["commands"] = [
            {"cable": rng.choice(CABLES), "mode": rng.choice(MODES), "setpoint": u(-0.3, 0.3)}
            for _ in range(rng.randint(1, 3))
        ]
    elif op == "contact_threshold":
        req["current_a"] = rng.choice([None, u(0.01, 20.0)])
        if rng.random() < 0.5:
            req["cable"] = rng.choice(CABLES)
    elif op == "move":
        req["position_m"] = [u(-1, 1), u(-1, 1), u(0, 1)]
        if rng.random() < 0.5:
            req["quat_wxyz"] = [1.0, 0.0, 0.0, 0.0]
        if rng.random() < 0.5:
            req["speed_m_s"] = u(0.01, 1.0)
    elif op == "record":
        req["run_dir"] = rng.choice(["fuzz_run", "a/b", "/tmp/outside", "../up"])
        req["recording_id"] = f"rec{rng.randint(0, 99)}"
    elif op == "add_object":
        kind = rng.choice(OBJECT_KINDS)
        req["spec"] = {"kind": kind, "position_m": [u(0.3, 0.6), u(0.3, 0.6), u(0.0, 0.2)], "fixed": True}
    elif op in ("remove_object", "contact_force"):
        req["name"] = rng.choice(["ball", "cup", "x" * 40])
    elif op == "drive":
        req["holder"] = rng.choice(["fuzzer", "other", "é"])
        if rng.random() < 0.5:
            req["lease_s"] = u(0.1, 10.0)
    return req


def _break(req: dict[str, Any], rng: random.Random) -> dict[str, Any] | list | Any:
    """One of many ways to break a request (as decoded JSON)."""
    req = json.loads(json.dumps(req))
    keys = [k for k in req if k != "op"]
    how = rng.randrange(8)
    if how == 0 and keys:
        del req[rng.choice(keys)]
    elif how == 1:
        req[rng.choice(["surprise", "Op", "lease_s", "commands", "spec", "id"])] = rng.choice(NASTY)
    elif how in (2, 3) and keys:
        req[rng.choice(keys)] = rng.choice(NASTY)
    elif how == 4 and "commands" in req:
        cmd = req["commands"][0]
        cmd[rng.choice(["cable", "mode", "setpoint", "extra"])] = rng.choice(NASTY)
    elif how == 5 and "spec" in req:
        req["spec"][rng.choice(["position_m", "mass_kg", "diameter_m", "quat_wxyz", "kind", "name"])] = (
            rng.choice(NASTY))
    elif how == 6:
        req["op"] = rng.choice(NASTY)
    else:
        return rng.choice([[req], req.get("op"), None, 5, "op"])
    return req


def _raw_breaks(rng: random.Random, op: str) -> bytes:
    """Breaks of the JSON text itself."""
    how = rng.randrange(7)
    if how == 0:
        return bytes(rng.randrange(256) for _ in range(rng.randint(0, 200)))
    if how == 1:
        depth = rng.choice([20, 200, 5000])
        return b'{"op": "' + op.encode() + b'", "id": ' + b"[" * depth + b"]" * depth + b"}"
    if how == 2:
        return b'{"op": "' + op.encode() + b'", "id": ' + b"9" * rng.choice([400, 5000]) + b"}"
    if how == 3:
        return b'{"op": "' + op.encode() + b'", "op": "info"}'
    if how == 4:
        text = json.dumps({"op": op, "id": 1})
        return text[: rng.randint(0, len(text) - 1)].encode()
    if how == 5:
        return json.dumps({"op": op, "pad": "x" * rng.choice([70_000, 200_000])}).encode()
    return b'{"op": "' + op.encode() + b'", "setpoint": NaN, "x": Infinity, "y": -Infinity}'


def payloads(op: str, count: int, seed: int, lease: Callable[[], str | None]) -> Iterator[bytes]:
    """`count` payloads for `op`: about 1 in 5 valid, the rest broken (3 in 4 of those as JSON values,
    1 in 4 as text); 9 in 10 carry the lease token `lease()` gives at the time."""
    rng = random.Random(f"{seed}:{op}")
    for _ in range(count):
        req = _valid(op, rng, lease() if rng.random() < 0.9 else None)
        roll = rng.random()
        if roll < 0.2:
            yield json.dumps(req).encode()
        elif roll < 0.8:
            yield json.dumps(_break(req, rng)).encode()
        else:
            yield _raw_breaks(rng, op)


def all_ops() -> list[str]:
    """Every op an agent serves."""
    return sorted(OPS)


# --- mission files ----------------------------------------------------------------------------------------
NASTY_YAML = [
    ".nan", ".inf", "-.inf", "1e999", "-5", "true", "null", "[]", "{}", "'x'", "[[[[[[[[[[1]]]]]]]]]]",
    "!!python/object/apply:os.system ['true']", "&a 1", "*a", "'" + "x" * 500 + "'", "ghost_arm",
    "dragon", "500 m/s", "-1 N", "${nope}", "0x10", "~",
]


def mission_files(sources: list[Path], count: int, seed: int) -> Iterator[tuple[str, bytes]]:
    """`count` (name, content) mission files mutated from the `sources`."""
    rng = random.Random(f"{seed}:missions")
    texts = [p.read_text() for p in sources]
    for i in range(count):
        lines = rng.choice(texts).splitlines()
        how = rng.randrange(9)
        if how == 0 and lines:  # drop lines
            for _ in range(rng.randint(1, 4)):
                lines.pop(rng.randrange(len(lines)))
        elif how in (1, 2, 3):  # a value replaced by a hostile one
            for _ in range(rng.randint(1, 3)):
                j = rng.randrange(len(lines))
                if ":" in lines[j]:
                    key = lines[j].split(":", 1)[0]
                    lines[j] = f"{key}: {rng.choice(NASTY_YAML)}"
        elif how == 4 and lines:  # a duplicated line (duplicate keys)
            j = rng.randrange(len(lines))
            lines.insert(j, lines[j])
        elif how == 5:  # indentation broken
            j = rng.randrange(len(lines))
            lines[j] = " " * rng.randint(1, 7) + lines[j]
        elif how == 6:  # an anchor bomb appended
            bomb = ['b0: &b0 ["x", "x", "x", "x", "x", "x", "x", "x"]']
            for k in range(1, rng.randint(3, 9)):
                bomb.append(f"b{k}: &b{k} [" + ", ".join([f"*b{k - 1}"] * 8) + "]")
            lines += bomb
        elif how == 7:  # truncated
            lines = lines[: rng.randint(0, len(lines))]
        text = "\n".join(lines) + "\n"
        data = text.encode()
        if how == 8:  # bytes flipped, some not UTF-8
            raw = bytearray(data)
            for _ in range(rng.randint(1, 8)):
                raw[rng.randrange(len(raw))] = rng.randrange(256)
            data = bytes(raw)
        yield f"fuzz_{i:04d}.yaml", data
