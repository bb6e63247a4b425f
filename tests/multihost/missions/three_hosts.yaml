# A short mission over three hosts (multi-host test bed, tests/multihost/bed.py): the drone
# companion's drone_arm, the arm host's planar_arm and rigid_arm, run from the operator host.
name: three_hosts
fleet: mh
description: one small move of each device, on two device hosts, from a third
steps:
  - type: activate
    devices: [drone_arm, planar_arm, rigid_arm]
  - type: cables
    device: planar_arm
    set: [{cable: left, mode: position, setpoint: -0.01 m}]
    hold_s: 0.5
  - type: cables
    device: drone_arm
    set: [{cable: c1, mode: position, setpoint: -0.01 m}]
    hold_s: 0.5
  - type: move_mount
    device: rigid_arm
    position_m: [0.3, 0.05, 0.5]
    timeout_s: 10
  - type: safe
    devices: [drone_arm, planar_arm, rigid_arm]
