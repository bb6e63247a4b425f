# The drone grasps a plastic barrel by its handle with the 1 m 3-cable arm under it (the paper's
# Figure 5F): take off, fly to a hover point beside the barrel, hold, whip the arm toward the handle
# and curl it, climb with the barrel, fly back, lower it, release, land.
#   spirob-fleet up                      (one terminal: router, agents, vehicle sim, drone agent)
#   spirob-fleet mission run missions/drone_hover_grasp.yaml
# Frames: the scene is in drone_arm's simulation, in the world ENU frame of the drone's pose (x east,
# y north, z up; the drone takes off at the origin); drone go-tos are local NED (north, east, down).
# With yaw 0 the drone faces north, so the arm's whip (away from cable c1) goes north (+y): the
# hover point is computed from the barrel's position (the mean of its readings): 0.13 m south of the
# handle and 1.06 m above the barrel's base, where the whip's catch was measured. The barrel's
# handle bar lies east-west, across the whip.
# Status (17 Dec 2026, benchmarks/drone_grasp.py, the whole chain on simulated time from hover starts
# drawn over 0.08-0.35 m south and ±0.10 m across, 2 cm noise, gusts ≤ 1 m/s, yaw ±20°): with the fixed
# put-down, 46/50 on fresh seed 3843237551 (mujoco 4.1.0) and 41/50 on fresh seed 3746513909 (4.0.1);
# with set_down, 43/50 on fresh seed 1872153528 (4.1.0); with its 5 cm back-off and 12 whips (code
# 1141b3d, before the 1 m knock limit), 45/50 on fresh seed 2185209092 and 45/50 on fresh seed 989200154 (4.1.0); successes took 1-10 whips.
# On 609274f (set_down bounded by its readings, check_placed): 46/50 on fresh seed 1643874125 and 46/50 on
# fresh seed 2117003545 (4.1.0), all 8 failures in the grasp (7 with 12 empty whips, 1 knocked over).
# Live (`spirob-fleet up --only devices/drone.yaml devices/drone_arm.yaml`, then this mission): 10/10 in
# a row with the fixed put-down (92-486 s a run); with set_down bounded by its readings and check_placed
# (149dbe2), the 9 runs that finished all succeeded (286-1019 s a run: the arm's simulation, 0.73-0.8x
# real time holding the barrel, sends set_down its readings 42-212 s late, and it waits); on 4377db2,
# 9/10 in a row (1-12 whips, 76-307 s a run; the one failure: its first whip knocked the barrel over;
# benchmarks/results/drone_live_series.json); the demo on 609274f: 5 of 5 (1-7 whips, 95-705 s); the demo (`./scripts/demo`, e09e8fc): 5 of 5 runs
# (1-4 whips, 121-1017 s; in the 4-whip run the arm's simulation, at ~0.5x real time, was 442 s behind
# the drone at the set-down, under the agent's 600 s lag cap). Steps that act on or judge the arm's
# physics wait for a lagging simulation to reach the drone's time (spirob_fleet/mission/device_sync.py).
# The arm's simulation uses pyramidal friction cones (devices/drone_arm.yaml; ~2x faster) and its
# mount follows the drone's poses tick by tick on their own stamps (backends/mount_path.py).
# The grasp is measured, not assumed: whip_grasp tells a hold from a miss by the curl cables, and
# check_lifted, after the climb, compares the barrel's rise with the arm's base's rise in the
# simulation since the grasp (held_lift), and fails when the barrel stayed behind.
name: drone_hover_grasp
description: the drone hovers beside a barrel, the arm whips to its handle, curls, lifts and carries it
# An abort holds the drone where it is (every in-flight go-to cancelled); a failed mission sends it home
# (RTL) and waits for it to land, so that the next run finds it on the ground.
on_abort: hold
on_failure: rtl
# drone_arm's simulation has no floor (the drone stands on the ground with the arm hanging 1 m under
# it): a fixed ground pad from 1 m to 6 m north, 3 m wide, carries the barrel and, later, where it is
# put down (wide, so that a barrel knocked over by a missed whip stays on it rather than falling away).
scene:
  drone_arm:
    # 0.5 m thick: the arm presses the lowered barrel onto it, and through a 5 cm pad the barrel tunnelled
    - {kind: box, name: ground, size_m: [3.0, 5.0, 0.5], position_m: [0.0, 3.5, -0.25], fixed: true}
    - {kind: barrel, name: barrel, position_m: [0.0, 3.14, 0.0], quat_wxyz: [0.7071068, 0.0, 0.0, 0.7071068]}
steps:
  - type: activate
    devices: [drone_arm]
  - {type: drone, name: arm the drone, action: arm}
  - {type: drone, name: take off, action: takeoff, altitude_m: 2.0}
  - {type: drone, name: approach high, action: goto, position_ned_m: [2.0, 0.0, -2.0], tolerance_m: 0.3}
  - {type: drone, name: descend to the hover start, action: goto, position_ned_m: [2.64, 0.0, -1.41],
     tolerance_m: 0.2}
  # the hover start: 0.5 m south of the barrel's handle, the arm clear above it
  - {type: drone, name: hover at the start, action: hold, duration_s: 1.0, tolerance_m: 0.3}
  # The grasp closes the loop on the arm's motors (spirob_fleet/mission/strategies/whip_grasp.py):
  # the hover point is computed from where the barrel is (the scene here, a camera on hardware, with
  # its error), the curl tightens when the curl cables feel the arm stopped by the handle, a miss is
  # told from the cables (the curl packs as tight as an empty one), and the next whip is planned from
  # what was seen (no contact: a step toward the barrel; a touch that slipped: half a step back).
  - type: whip_grasp
    name: grasp the handle
    device: drone_arm
    drone: drone
    target: {object: barrel}
    target_error_m: 0.0 m     # the scene's own pose; a camera's 1σ on hardware (its readings are averaged)
    # The standoff is where one whip of this arm catches the handle: from a still mount, 0.12-0.14 m
    # south of it (and with the handle turned 20°) the arm wraps it and lifts it; at 0.15-0.17 m and
    # 0.20-0.22 m it does not, nor 5 cm across the whip; under 0.115 m the hanging arm leans on the
    # barrel (benchmarks/drone_whip_probe.py, benchmarks/results/drone_whip_catch_map.json).
    standoff_m: 0.13 m        # the arm hangs 0.13 m south of the handle, 1.06 m above the barrel's base
    min_standoff_m: 0.12 m
    step_m: 0.01 m            # the catch is ~3 cm deep: a step of 2 cm jumps across it
    above_m: 1.06 m
    # One whip catches the handle in ~45 % of tries at a hover in the catch band, and in ~27 % under
    # gusts of ~1 m/s (1σ), whatever the standoff within 0.08-0.17 m (344 whips of three benchmark runs,
    # benchmarks/results/drone_grasp*.json): the catch is a chaotic outcome, retried, not aimed. At
    # 27 % a whip, 8 whips all miss 8 % of the time, 12 whips 2 %.
    attempts: 12
    whip_cable: c1
    curl_cables: [c2, c3]
    throw_tension_n: 30 N
    # the grip stays at the throw's pull, and a held curl is locked in position: at 2 physics substeps
    # (devices/drone_arm.yaml) a 55 N grip pulled the hooked arm off the handle (packed to -0.145 m,
    # the barrel dragged 0.5 m); 30 N held it at rest 0.2 m up, but it still slides off as the climb
    # begins (issue #14; benchmarks/drone_grasp.py)
    grip_tension_n: 30 N
  # the climb in four go-tos of 0.31 m: one go-to of 1.24 m starts at 1.5 m/s (the position loop's
  # gain 1.2/s), which shakes the barrel out of the arm
  - {type: drone, name: climb with the barrel 1, action: goto, position_ned_m: [3.0, 0.0, -1.37], tolerance_m: 0.1}
  - {type: drone, name: climb with the barrel 2, action: goto, position_ned_m: [3.0, 0.0, -1.68], tolerance_m: 0.1}
  - {type: drone, name: climb with the barrel 3, action: goto, position_ned_m: [3.0, 0.0, -1.99], tolerance_m: 0.1}
  - {type: drone, name: climb with the barrel 4, action: goto, position_ned_m: [3.0, 0.0, -2.3], tolerance_m: 0.15}
  # the barrel must have risen with the arm's base since the grasp (in the arm's simulation)
  - {type: check_lifted, name: the barrel rose with the drone, device: drone_arm, object: barrel}
  - {type: drone, name: hold up, action: hold, duration_s: 2.0, tolerance_m: 0.5}
  # put down 1.2 m inside the pad's south edge (at 0.6 m the barrel, on its side, rolled off it)
  - {type: drone, name: fly back, action: goto, position_ned_m: [2.2, 0.0, -2.3], tolerance_m: 0.3}
  # down to the grasp's height (the hover's 1.06 m above the barrel's base), where benchmarks/drone_grasp.py
  # starts its set_down: the curl drew the handle up 0.2-0.27 m, so the barrel is still that far clear
  # of the pad, and set_down has that much (not 0.45 m) to feel its way down; a simulation lagging real
  # time lets it descend only max_unconfirmed_m per lag
  # (in two go-tos, as the climb: one of 1.24 m starts the position loop at 1.5 m/s)
  - {type: drone, name: lower the barrel 1, action: goto, position_ned_m: [2.2, 0.0, -1.68], tolerance_m: 0.1}
  - {type: drone, name: lower the barrel 2, action: goto, position_ned_m: [2.2, 0.0, -1.06], tolerance_m: 0.05}
  # set it down where the cables feel the pad take its weight: the locked curl cables' tension falls
  # (30 N → 24.6 N within 1 cm of touching down, in the simulation). A fixed put-down height cannot
  # know where the pad is: the curl draws the handle up 0.2-0.27 m, and a release in the air tips it over
  - type: set_down
    name: set the barrel down
    device: drone_arm
    drone: drone
    load_cables: [c2, c3]
    speed_m_s: 0.05 m/s
    max_descent_m: 0.6 m
    unload_fraction: 0.15   # of the carry's mean tension (live, readings swing ±4 N about 30 N)
    # felt 2-3 cm after the touch, the arm presses the barrel (hung ~14° off vertical) onto its rim, and
    # released there it tipped over; from its touch it drops a few mm onto its base and stands
    back_off_m: 0.05 m
  # release: relax the curling cables and pull the whip cable, which bends the arm the other way
  # and unhooks the handle (relaxed alone, the arm stayed hooked and dragged the barrel off the pad
  # in the climb away), then let the arm hang
  - type: cables
    name: release (uncurl off the handle)
    device: drone_arm
    # at once: set_down ended when the arm's simulation felt the barrel on the pad, so even a
    # simulation that lags the drone releases it there (waiting for it would double its lag)
    sync: false
    set:
      - {cable: c2, mode: relaxed}
      - {cable: c3, mode: relaxed}
      - {cable: c1, mode: position, setpoint: -0.06 m}
    hold_s: 2.0
  - type: safe
    name: let go (relax the cables)
    devices: [drone_arm]
    action: relax
  - {type: wait, name: let the arm hang, duration_s: 1.0}
  - {type: drone, name: climb away, action: goto, position_ned_m: [2.2, 0.0, -1.8], tolerance_m: 0.3}
  # the put-down and the release are judged from the cables, which cannot see the barrel tip over; in
  # simulation the scene can (once the arm's simulation has caught up with the climb away)
  - {type: check_placed, name: the barrel stands on the pad, device: drone_arm, object: barrel}
  - {type: drone, name: move aside, action: goto, position_ned_m: [-1.0, 0.0, -1.8], tolerance_m: 0.3}
  - {type: drone, name: land, action: land}
