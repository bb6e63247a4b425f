"""The cable-interface contract: every CableGroup backend in backends_under_test.py passes it.

Stated tolerances: position mode within `rig.position_tolerance_m` of its setpoint within 2 s;
speed mode moves the cable the commanded way within `rig.speed_tolerance_rel` (30 % unless a
backend states otherwise) of the commanded speed; force mode reports a
tension within ±25 % of its setpoint and pulls the cable in; hold keeps a loaded cable within the
position tolerance; relax lets a loaded cable pay out by more than 2 mm and its tension fall.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import pytest
from backends_under_test import Rig

from spirob_fleet.cable import CableCommand, CableGroup, CableMode, GroupState, Lifecycle, SafeAction
from spirob_fleet.errors import DeviceFault, LifecycleError, ReadOnlyDevice, SetpointOutOfRange


def run_until(rig: Rig, done: Callable[[GroupState], bool], timeout_s: float,
              dt_s: float = 0.02) -> GroupState:
    """Step the rig until `done(state)` or the timeout; returns the last state."""
    state = rig.step(0.0)
    elapsed = 0.0
    while not done(state) and elapsed < timeout_s:
        state = rig.step(dt_s)
        elapsed += dt_s
    return state


def driven(rig: Rig) -> CableGroup:
    """The rig's group, activated; skips read-only backends."""
    if rig.group.info.read_only:
        pytest.skip("read-only backend: takes no commands")
    rig.group.activate()
    assert rig.step(0.1).lifecycle is Lifecycle.ACTIVE
    return rig.group


def still_active(state: GroupState) -> GroupState:
    """The state, after checking the device did not fault meanwhile (the fault says why)."""
    assert state.lifecycle is Lifecycle.ACTIVE, f"device faulted: {state.fault}"
    return state


def cmd(cable: int, mode: CableMode, setpoint: float = 0.0) -> CableCommand:
    return CableCommand(cable=cable, mode=mode, setpoint=setpoint)


# --- every backend ---------------------------------------------------------------------------------
def test_starts_configured_and_reports_every_cable(rig: Rig) -> None:
    info = rig.group.info
    state = rig.step(0.1)
    assert rig.group.lifecycle is Lifecycle.CONFIGURED and state.lifecycle is Lifecycle.CONFIGURED
    assert len(state.cables) == len(info.cables) == len(state.modes) == len(state.setpoints)
    for reading in state.cables:
        assert math.isfinite(reading.length_m) and math.isfinite(reading.speed_m_s)
        if not info.read_only:
            assert math.isfinite(reading.tension_n) and math.isfinite(reading.motor_current_a)
        assert math.isfinite(reading.motor_temp_c) == info.reports_temperature
    assert state.fault is None


def test_device_timestamps_are_monotonic(rig: Rig) -> None:
    stamps = [rig.step(0.01).stamp_s for _ in range(30)]
    assert all(b >= a for a, b in itertools.pairwise(stamps))
    assert stamps[-1] > stamps[0]


def test_make_safe_is_accepted_in_every_state(rig: Rig) -> None:
    rig.group.make_safe()
    rig.group.make_safe(SafeAction.RELAX)
    rig.group.make_safe(SafeAction.HOLD)
    assert rig.step(0.05).lifecycle is Lifecycle.CONFIGURED


def test_fault_then_reset(rig: Rig) -> None:
    if rig.induce_fault is None or rig.clear_fault is None:
        pytest.skip("this backend cannot be made to fail")
    group = rig.group
    group.activate()
    rig.step(0.1)
    rig.induce_fault()
    state = run_until(rig, lambda s: s.lifecycle is Lifecycle.FAULT, timeout_s=2.0)
    assert state.lifecycle is Lifecycle.FAULT and state.fault
    if not group.info.read_only:
        safe_mode = CableMode.POSITION if group.info.safe_action is SafeAction.HOLD else CableMode.RELAXED
        assert set(state.modes) == {safe_mode}
        with pytest.raises(DeviceFault):
            group.command([cmd(0, CableMode.FORCE, 1.0)])
    with pytest.raises(DeviceFault):
        group.activate()
    with pytest.raises(DeviceFault):
        group.reset_fault()  # the cause is still there
    assert group.lifecycle is Lifecycle.FAULT
    rig.clear_fault()
    rig.step(0.3)
    group.reset_fault()
    assert group.lifecycle is Lifecycle.INACTIVE
    group.activate()
    assert rig.step(0.1).lifecycle is Lifecycle.ACTIVE


# --- motor-driven backends -------------------------------------------------------------------------
def test_commands_are_refused_unless_active(rig: Rig) -> None:
    if rig.group.info.read_only:
        pytest.skip("read-only backend: see test_read_only_refuses_every_command")
    group = rig.group
    with pytest.raises(LifecycleError):
        group.command([cmd(0, CableMode.RELAXED)])
    group.activate()
    assert group.lifecycle is Lifecycle.ACTIVE
    group.command([cmd(0, CableMode.FORCE, 2.0)])
    group.deactivate()
    state = rig.step(0.05)
    assert state.lifecycle is Lifecycle.INACTIVE
    safe_mode = CableMode.POSITION if group.info.safe_action is SafeAction.HOLD else CableMode.RELAXED
    assert set(state.modes) == {safe_mode}
    with pytest.raises(LifecycleError):
        group.command([cmd(0, CableMode.FORCE, 2.0)])
    group.activate()
    assert rig.step(0.05).lifecycle is Lifecycle.ACTIVE


def test_activation_holds_every_cable_where_it_is(rig: Rig) -> None:
    if rig.group.info.read_only:
        pytest.skip("read-only backend")
    before = rig.step(0.1)
    rig.group.activate()
    state = rig.step(0.3)
    assert set(state.modes) == {CableMode.POSITION}
    for setpoint, was, now in zip(state.setpoints, before.cables, state.cables, strict=True):
        assert abs(setpoint - was.length_m) < 0.003  # where it was when activated (relaxed cables creep)
        assert abs(now.length_m - setpoint) < rig.position_tolerance_m


@pytest.mark.parametrize("bad", [
    ("position", 1e3), ("position", -1e3), ("speed", 1e3), ("speed", -1e3), ("force", -1.0), ("force", 1e6),
])
def test_out_of_range_is_refused_all_or_none(rig: Rig, bad: tuple[str, float]) -> None:
    group = driven(rig)
    before = rig.step(0.0)
    good = cmd(0, CableMode.FORCE, 1.0)
    with pytest.raises(SetpointOutOfRange):
        group.command([good, cmd(len(group.info.cables) - 1, CableMode(bad[0]), bad[1])])
    after = rig.step(0.05)
    assert after.modes == before.modes and after.setpoints == before.setpoints


def test_unknown_cable_is_refused(rig: Rig) -> None:
    group = driven(rig)
    with pytest.raises(SetpointOutOfRange, match="no cable"):
        group.command([CableCommand(cable="no_such_cable", mode=CableMode.RELAXED)])
    with pytest.raises(SetpointOutOfRange):
        group.command([CableCommand(cable=len(group.info.cables), mode=CableMode.RELAXED)])


def test_position_mode_converges(rig: Rig) -> None:
    group = driven(rig)
    start = rig.step(0.0)
    targets = [c.length_m - 0.02 * (1 if i % 2 == 0 else -0.5) for i, c in enumerate(start.cables)]
    group.command([cmd(i, CableMode.POSITION, t) for i, t in enumerate(targets)])
    tol = rig.position_tolerance_m

    def converged(s: GroupState) -> bool:
        return all(abs(c.length_m - t) < tol and abs(c.speed_m_s) < 0.01 for c, t in zip(s.cables, targets,
                                                                                      strict=True))

    state = still_active(run_until(rig, converged, timeout_s=2.0))
    errors = [c.length_m - t for c, t in zip(state.cables, targets, strict=True)]
    assert all(abs(e) < tol for e in errors), f"position errors {errors} m, tolerance {tol} m"


@pytest.mark.parametrize("speed_m_s", [-0.02, 0.02])
def test_speed_mode_moves_the_cable_the_commanded_way(rig: Rig, speed_m_s: float, request) -> None:
    gap = (rig.known_gaps or {}).get("test_speed_mode_moves_the_cable_the_commanded_way")
    if gap:
        request.applymarker(pytest.mark.xfail(reason=gap, strict=False))
    group = driven(rig)
    if speed_m_s > 0:  # pull in first, so paying out stays on a taut cable
        group.command([cmd(0, CableMode.POSITION, rig.step(0.0).cables[0].length_m - 0.03)])
        rig.step(0.8)
    group.command([cmd(0, CableMode.SPEED, speed_m_s)])
    rig.step(0.2)  # settle
    start = rig.step(0.0)
    speeds = [rig.step(0.02).cables[0].speed_m_s for _ in range(20)]
    end = still_active(rig.step(0.0))
    elapsed = end.stamp_s - start.stamp_s
    moved = end.cables[0].length_m - start.cables[0].length_m
    assert moved / elapsed == pytest.approx(speed_m_s, rel=rig.speed_tolerance_rel)
    assert sum(speeds) / len(speeds) == pytest.approx(speed_m_s, rel=rig.speed_tolerance_rel)


def test_force_mode_raises_tension_and_pulls_in(rig: Rig) -> None:
    group = driven(rig)
    group.command([cmd(0, CableMode.RELAXED)])
    relaxed = rig.step(0.3).cables[0]
    force_n = 15.0
    group.command([cmd(0, CableMode.FORCE, force_n)])
    state = still_active(rig.step(0.6))
    assert state.modes[0] is CableMode.FORCE and state.setpoints[0] == force_n
    assert state.cables[0].tension_n == pytest.approx(force_n, rel=0.25)
    assert state.cables[0].tension_n > relaxed.tension_n + 0.5 * force_n
    if rig.elastic_load:
        assert state.cables[0].length_m < relaxed.length_m - 0.005


def test_make_safe_hold_keeps_and_relax_releases_a_loaded_cable(rig: Rig) -> None:
    group = driven(rig)
    pulled_m = rig.step(0.0).cables[0].length_m - 0.04
    group.command([cmd(0, CableMode.POSITION, pulled_m)])
    run_until(rig, lambda s: abs(s.cables[0].length_m - pulled_m) < rig.position_tolerance_m, timeout_s=2.0)
    rig.step(0.2)

    group.make_safe(SafeAction.HOLD)
    held = rig.step(0.0)
    assert set(held.modes) == {CableMode.POSITION}
    later = rig.step(0.4)
    for a, b in zip(held.cables, later.cables, strict=True):
        assert abs(b.length_m - a.length_m) < rig.position_tolerance_m

    group.make_safe(SafeAction.RELAX)
    state = still_active(rig.step(0.6))
    assert set(state.modes) == {CableMode.RELAXED}
    assert abs(state.cables[0].tension_n) < 0.3 * abs(later.cables[0].tension_n) + 0.5
    if rig.elastic_load:
        assert state.cables[0].length_m > later.cables[0].length_m + 0.002


# --- read-only backends ----------------------------------------------------------------------------
def test_read_only_refuses_every_command(rig: Rig) -> None:
    group = rig.group
    if not group.info.read_only:
        pytest.skip("motor-driven backend")
    every = [cmd(0, mode, 0.0) for mode in CableMode]
    for lifecycle_step in (lambda: None, group.activate):
        lifecycle_step()
        for command in every:
            with pytest.raises(ReadOnlyDevice):
                group.command([command])
    state = rig.step(0.05)
    assert state.lifecycle is Lifecycle.ACTIVE and len(state.cables) == len(group.info.cables)


def test_read_only_reports_cables_moved_by_hand(rig: Rig) -> None:
    if not rig.group.info.read_only or rig.move_by_hand is None:
        pytest.skip("not a hand-driven backend")
    start = rig.step(0.1)
    moves = [0.004 * (1 if i % 2 == 0 else -1) for i in range(len(start.cables))]
    rig.move_by_hand(moves)
    tol = rig.position_tolerance_m

    def moved(s: GroupState) -> bool:
        return all(abs(c.length_m - (b.length_m + d)) < tol for c, b, d in zip(s.cables, start.cables, moves,
                                                                              strict=True))

    state = run_until(rig, moved, timeout_s=1.0)
    assert moved(state), [c.length_m for c in state.cables]
