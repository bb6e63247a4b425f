# Pick cycles of the 6-arm array gripper on the rigid arm (the paper's Figure 6B–C), in simulation.
#
# Every object stands at its own station on the table (trees on their base disc). Each cycle picks one
# object where it is now: approach above it with the gripper open (outer cable group pulled: the arms
# curl outwards and up), descend, uncurl the arms round it (outer relaxed, inner group pulled in on a
# ramp, its tension capped), lift, check the hold (it rose with the gripper and the cable is loaded),
# then open the arms (outer group) and let it drop back. A failed pick is skipped, so the run ends
# with the success rate per object (each repeat's `success_rate`).
#
#   spirob-fleet mission run missions/array_pick_cycles.yaml --local
#
# Heights are the mount's flange above the object's position (a tree's or pot's base, a ball's
# centre): 1 cm over a tree's highest branch tip (2.5-29 mm above its 0.21 m trunk for 2-16 branches;
# taller than the arms' curled bundle, ~9.5 cm: they curl along it; over the trunk only, the upper
# branches stood among the arms' roots and the opened arms clamped them there, so the tree stayed),
# 88 mm above the ball's top (the arms unroll past it and curl in under it), and 65 mm over the pot's rim
# (the open arms reach 50-59 mm below the flange: lower, the descent presses them onto the rim with
# 250-450 N; benchmarks/array_pick.py's OBJECTS says how each height was found). A `repeat` substitutes
# `${item}` into strings only, so objects with their own grasp height get their own repeat.
# benchmarks/array_pick.py places and removes a fresh, jittered object for every trial.
# The cycle's tuning is in the step: open_tension_n, curl_pull_m, curl_ramp_s, curl_time_s, hold_grasp
# (tension: the grasping motor keeps pulling with curl_tension_n from the lift on; length: it holds the
# cable's length), max_lift_m, lift_speed_m_s, hold_rise_fraction, hold_min_tension_n, release_s
# (defaults: the values used here).
name: array_pick_cycles
description: N pick cycles per object with the array gripper; success rate per object
scene:
  array_gripper:
    - {kind: tree, name: tree2, branches: 2, position_m: [-0.3, -0.25, 0.0]}
    - {kind: tree, name: tree4, branches: 4, position_m: [0.0, -0.25, 0.0]}
    - {kind: tree, name: tree8, branches: 8, position_m: [0.3, -0.25, 0.0]}
    - {kind: tree, name: tree16, branches: 16, position_m: [-0.3, 0.25, 0.0]}
    - {kind: sphere, name: ball, diameter_m: 0.065, mass_kg: 0.058, position_m: [0.0, 0.25, 0.0325]}
    - {kind: pot, name: pot, diameter_m: 0.16, height_m: 0.12, mass_kg: 0.05, position_m: [0.3, 0.25, 0.0]}
steps:
  - type: activate
    devices: [array_gripper, rigid_arm]
  - type: repeat
    name: tree2
    over: [tree2]
    var: item
    times_each: 1  # N cycles per object: raise it for rates over more trials (≈ 1–3 min of CPU per cycle)
    steps:
      - &pick
        type: array_pick
        name: pick ${item}
        gripper: array_gripper
        mount: rigid_arm
        object: ${item}
        approach_height_m: 0.45 m
        grasp_height_m: 0.2225 m
        lift_height_m: 0.45 m
        curl_tension_n: 30 N  # trees: 60 N did not pick them more often (benchmarks/array_pick.py)
        curl_time_s: 4 s      # the coils' time to form round the object before the lift
        lift_speed_m_s: 0.05 m/s
        release_tension_n: 20 N
        mount_speed_m_s: 0.25 m/s
        settle_s: 0.5 s
        timeout_s: 30 s
        on_failure: skip
  - type: repeat
    name: tree4
    over: [tree4]
    var: item
    times_each: 1
    steps:
      - {<<: *pick, grasp_height_m: 0.2375 m}
  - type: repeat
    name: tree8
    over: [tree8]
    var: item
    times_each: 1
    steps:
      - {<<: *pick, grasp_height_m: 0.245 m}
  - type: repeat
    name: tree16
    over: [tree16]
    var: item
    times_each: 1
    steps:
      - {<<: *pick, grasp_height_m: 0.2487 m}
  - type: repeat
    name: ball
    over: [ball]
    var: item
    times_each: 1
    steps:
      # the paper's 60 N (Figure 6E: "actuated by a maximum force of 60 N"): objects without branches
      # are held by the arms' squeeze, which grows with the pull (benchmarks/array_pick.py)
      - {<<: *pick, grasp_height_m: 0.12 m, curl_tension_n: 60 N}
  - type: repeat
    name: pot
    over: [pot]
    var: item
    times_each: 1
    steps:
      - {<<: *pick, grasp_height_m: 0.185 m, curl_tension_n: 60 N}
  - type: move_mount
    name: home
    device: rigid_arm
    position_m: [0.3, 0.0, 0.6]
  - type: scene
    name: clear the table
    device: array_gripper
    remove: [tree2, tree4, tree8, tree16, ball, pot]
