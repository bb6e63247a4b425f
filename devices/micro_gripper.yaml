# The pen-handle micro gripper: two sliders move its cables by hand; it only reports them.
name: micro_gripper
kind: cable_group
description: pen-handle micro SpiRob gripper, hand-driven sliders, read-only
design: micro_gripper
backend: sim
backends:
  sim: {}
  ideal: {}
  pen_serial: {port: /dev/ttyUSB0, baudrate: 115200}
cables:
  - name: left
    spool_radius_m: 0.005
    limits: {min_length_m: -0.02, max_length_m: 0.005, max_speed_m_s: 0.1, max_tension_n: 20.0}
  - name: right
    spool_radius_m: 0.005
    limits: {min_length_m: -0.02, max_length_m: 0.005, max_speed_m_s: 0.1, max_tension_n: 20.0}
read_only: true
safe_action: relax
telemetry_hz: 100
