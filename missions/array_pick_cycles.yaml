# Pick cycles of the 6-arm array gripper on the rigid arm (the paper's Figure 6B–C), in simulation.
#
# Every object stands at its own station on the table (trees on their base disc). Each cycle picks one object where it is now: approach above it, descend
# around it, bend the arms in (inner cable group), lift, check the hold (it rose with the gripper and
# the cable is loaded), then open the arms (outer group) and let it drop back. A failed pick is
# skipped, so the run ends with the success rate per object (the repeat's `success_rate`).
#
#   spirob-fleet mission run missions/array_pick_cycles.yaml --local
#
# Heights are the mount's flange above the object's position (a tree's or pot's base, a ball's centre).
# The objects stand at stations (placed once by the `scene` section) because a `repeat` substitutes
# `${item}` into strings only: a `scene` step cannot add a different object spec per item.
# benchmarks/array_pick.py places and removes a fresh object for every trial.
name: array_pick_cycles
description: N pick cycles per object with the array gripper; success rate per object
scene:
  array_gripper:
    - {kind: tree, name: tree2, branches: 2, position_m: [-0.3, -0.25, 0.0]}
    - {kind: tree, name: tree4, branches: 4, position_m: [0.0, -0.25, 0.0]}
    - {kind: tree, name: tree8, branches: 8, position_m: [0.3, -0.25, 0.0]}
    - {kind: sphere, name: ball, diameter_m: 0.065, mass_kg: 0.058, position_m: [0.0, 0.25, 0.0325]}
    - {kind: pot, name: pot, diameter_m: 0.16, height_m: 0.12, position_m: [0.3, 0.25, 0.0]}
steps:
  - type: activate
    devices: [array_gripper, rigid_arm]
  - type: repeat
    name: pick cycles
    over: [tree2, tree4, tree8, ball, pot]
    var: item
    times_each: 1  # N cycles per object: raise it for rates over more trials (≈ 1–4 min of CPU per cycle)
    steps:
      - type: array_pick
        name: pick ${item}
        gripper: array_gripper
        mount: rigid_arm
        object: ${item}
        approach_height_m: 0.55 m
        grasp_height_m: 0.30 m
        lift_height_m: 0.55 m
        curl_tension_n: 60 N
        release_tension_n: 20 N
        mount_speed_m_s: 0.25 m/s
        settle_s: 0.5 s
        timeout_s: 30 s
        on_failure: skip
  - type: move_mount
    name: home
    device: rigid_arm
    position_m: [0.3, 0.0, 0.6]
  - type: scene
    name: clear the table
    device: array_gripper
    remove: [tree2, tree4, tree8, ball, pot]
