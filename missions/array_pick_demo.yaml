# One pick cycle of the 6-arm array gripper on the rigid arm (the paper's Figure 6B), as the demo runs
# it: approach above an 8-branch tree with the gripper open (outer group), descend, uncurl the arms round
# its crown (inner group), lift, check the hold, release, go home.
# missions/array_pick_cycles.yaml runs N cycles over several objects and reports rates per object.
#   spirob-fleet mission run missions/array_pick_demo.yaml          # with `spirob-fleet up` running
name: array_pick_demo
description: one array-gripper pick cycle on an 8-branch tree
scene:
  array_gripper:
    - {kind: tree, name: tree8, branches: 8, position_m: [0.3, -0.25, 0.0]}
steps:
  - type: activate
    devices: [array_gripper, rigid_arm]
  - type: array_pick
    name: pick tree8
    gripper: array_gripper
    mount: rigid_arm
    object: tree8
    approach_height_m: 0.45 m
    grasp_height_m: 0.245 m  # 1 cm over its highest branch tip (0.235 m; benchmarks/array_pick.py)
    lift_height_m: 0.395 m  # the 15 cm lift of the pick benchmark (its max_lift_m) over the grasp height
    curl_tension_n: 30 N  # a tree's pull: 60 N did not pick trees more often (benchmarks/array_pick.py)
    curl_time_s: 4 s      # the coils' time to form round the object before the lift
    lift_speed_m_s: 0.05 m/s
    release_tension_n: 20 N
    mount_speed_m_s: 0.25 m/s
    settle_s: 0.5 s
    timeout_s: 60 s
  - type: move_mount
    name: home
    device: rigid_arm
    position_m: [0.3, 0.0, 0.6]
    timeout_s: 20 s
  - type: scene
    name: clear the table
    device: array_gripper
    remove: [tree8]
