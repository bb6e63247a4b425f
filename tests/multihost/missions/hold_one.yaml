# Drive drone_arm alone and hold (tests/multihost: its host is cut off during the hold). A second
# driven device on another host can go safe too when the cut-off host's Zenoh lease expires (see
# benchmarks/multihost.py, "collateral"), which this test of the cut-off device leaves out.
name: hold_one
fleet: mh
description: hold drone_arm in position for 14 s from the operator host
steps:
  - type: activate
    devices: [drone_arm]
  - type: cables
    name: hold both
    device: drone_arm
    set: [{cable: c1, mode: position, setpoint: -0.01 m}]
    hold_s: 14
  - type: safe
    devices: [drone_arm]
