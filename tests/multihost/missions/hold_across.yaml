# Drive a device on each device host and hold both (tests/multihost: a host is cut off during the hold).
# on_failure: abort (the default) — a lost or watchdog-stopped device ends the mission.
name: hold_across
fleet: mh
description: hold planar_arm and drone_arm in position together for 14 s, from the operator host
steps:
  - type: activate
    devices: [drone_arm, planar_arm]
  - type: parallel
    name: hold both
    steps:
      - type: cables
        device: planar_arm
        set: [{cable: left, mode: position, setpoint: -0.01 m}]
        hold_s: 14
      - type: cables
        device: drone_arm
        set: [{cable: c1, mode: position, setpoint: -0.01 m}]
        hold_s: 14
  - type: safe
    devices: [drone_arm, planar_arm]
