"""Fuzzing, the suite's share (benchmarks/fuzz.py runs the full count and records reply latencies):
every payload of every op gets a valid ack or a typed error (no silence, no agent failure, no logged
traceback) and the agents are alive and publishing afterwards; every fuzzed mission file is
reported valid or invalid by `mission validate`, never a crash. A fresh seed each run (printed), or
SPIROB_FUZZ_SEED to replay one."""

from __future__ import annotations

import os
import random

import pytest

from tests.fuzz.harness import agents_alive, fuzz_fleet, fuzz_missions, fuzz_ops

PER_OP = 40
MISSIONS = 60


@pytest.fixture
def seed() -> int:
    value = int(os.environ.get("SPIROB_FUZZ_SEED") or random.SystemRandom().randrange(2**31))
    print(f"fuzz seed {value} (replay: SPIROB_FUZZ_SEED={value})")
    return value


def test_every_fuzzed_payload_of_every_op_gets_an_ack_or_a_typed_error(tmp_path, seed):
    with fuzz_fleet(tmp_path) as (raw, agents):
        outcomes = fuzz_ops(raw, agents, PER_OP, seed)
        alive = agents_alive(raw, agents)
    failures = {op: o.failures[:3] for op, o in outcomes.items() if o.failures}
    assert not failures, f"seed {seed}: {failures}"
    silent = {op: o.silent for op, o in outcomes.items() if o.silent}
    assert not silent, f"seed {seed}: no reply to {silent}"
    for op, o in outcomes.items():
        assert o.sent == PER_OP and o.acks + o.typed_errors == o.sent, (op, o)
    assert sum(o.acks for o in outcomes.values()) > 0  # the valid share really is served
    assert alive == {"planar_arm": True, "rigid_arm": True}, f"seed {seed}"


def test_every_fuzzed_mission_file_is_judged_never_crashes(tmp_path, seed):
    outcome = fuzz_missions(tmp_path, MISSIONS, seed)
    assert outcome.crashes == [], f"seed {seed}"
    assert outcome.files == MISSIONS and outcome.ok + outcome.refused == MISSIONS
    assert outcome.refused > MISSIONS // 3  # most mutations break the file, and are caught
