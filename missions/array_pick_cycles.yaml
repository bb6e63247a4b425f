# Pick cycles of the 6-arm array gripper on the rigid arm (the paper's Figure 6B–C), in simulation.
#
# Every object stands at its own station on the table (trees in a small fixed cup: a free tree has
# no foot and falls over). Each cycle picks one object where it is now: approach above it, descend
# around it, bend the arms in (inner cable group), lift, check the hold (it rose with the gripper and
# the cable is loaded), then open the arms (outer group) and let it drop back. A failed pick is
# skipped, so the run ends with the success rate per object (the repeat's `success_rate`).
#
#   spirob-fleet mission run missions/array_pick_cycles.yaml --local
#
# Heights are the mount's flange above the object's position (a tree's or pot's base, a ball's centre).
name: array_pick_cycles
description: N pick cycles per object with the array gripper; success rate per object
scene:
  array_gripper:
    - {kind: pot, name: cup_tree2, diameter_m: 0.03, height_m: 0.05, wall_m: 0.003, fixed: true,
       position_m: [-0.3, -0.25, 0.0]}
    - {kind: tree, name: tree2, branches: 2, position_m: [-0.3, -0.25, 0.004]}
    - {kind: pot, name: cup_tree4, diameter_m: 0.03, height_m: 0.05, wall_m: 0.003, fixed: true,
       position_m: [0.0, -0.25, 0.0]}
    - {kind: tree, name: tree4, branches: 4, position_m: [0.0, -0.25, 0.004]}
    - {kind: pot, name: cup_tree8, diameter_m: 0.03, height_m: 0.05, wall_m: 0.003, fixed: true,
       position_m: [0.3, -0.25, 0.0]}
    - {kind: tree, name: tree8, branches: 8, position_m: [0.3, -0.25, 0.004]}
    - {kind: pot, name: cup_tree16, diameter_m: 0.03, height_m: 0.05, wall_m: 0.003, fixed: true,
       position_m: [-0.3, 0.25, 0.0]}
    - {kind: tree, name: tree16, branches: 16, position_m: [-0.3, 0.25, 0.004]}
    - {kind: sphere, name: ball, diameter_m: 0.065, mass_kg: 0.058, position_m: [0.0, 0.25, 0.0325]}
    - {kind: pot, name: pot, diameter_m: 0.16, height_m: 0.12, position_m: [0.3, 0.25, 0.0]}
steps:
  - type: activate
    devices: [array_gripper, rigid_arm]
  - type: repeat
    name: pick cycles
    over: [tree2, tree4, tree8, tree16, ball, pot]
    var: item
    times_each: 2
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
    remove: [tree2, cup_tree2, tree4, cup_tree4, tree8, cup_tree8, tree16, cup_tree16, ball, pot]
