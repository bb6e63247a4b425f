# The 6-arm array gripper on the rigid arm: one motor pulls all outer cables (curl, outwards: the
# gripper opens), one all inner cables (uncurl, on inwards round the object: the grasp); the max
# tension is shared by the six arms of a group. Arms on a 40 mm circle: six 30 mm bases with 12 mm
# gaps (benchmarks/array_pick.py widens it for more arms, as the paper had to).
name: array_gripper
kind: cable_group
description: 6-SpiRob array gripper, two M2006 motors (outer curls, inner uncurls)
design: array_arm
backend: sim
backends:
  sim: {circle_radius_m: 0.04}
  ideal: {}
  dji_can: {interface: socketcan, channel: can0, bitrate: 1000000}
cables:
  - name: outer
    group: outer
    motor: M2006
    bus_id: 1
    spool_radius_m: 0.012
    limits: {min_length_m: -0.15, max_length_m: 0.05, max_speed_m_s: 0.15, max_tension_n: 60.0}
  - name: inner
    group: inner
    motor: M2006
    bus_id: 2
    spool_radius_m: 0.012
    limits: {min_length_m: -0.15, max_length_m: 0.05, max_speed_m_s: 0.15, max_tension_n: 60.0}
# Six arms per motor cannot all be seen taut at once: the operator confirms they hang straight.
homing: {method: operator}
safe_action: hold
watchdog_s: 0.5
telemetry_hz: 200
mount: rigid_arm
