# The paper's 2-cable planar SpiRob (Fig. 3: 24 units, 45 cm), on its GM6020 control terminal.
# Change `backend: sim` to `backend: dji_can` to drive the real motors with the same file.
name: planar_arm
kind: cable_group
description: 2-cable planar SpiRob (fig. 3), two GM6020 direct-drive motors
design: fig3_planar
backend: sim
backends:
  sim: {}
  ideal: {}
  dji_can: {interface: socketcan, channel: can0, bitrate: 1000000}
cables:
  - name: left
    motor: GM6020
    bus_id: 1
    spool_radius_m: 0.015
    limits: {min_length_m: -0.25, max_length_m: 0.05, max_speed_m_s: 0.2, max_tension_n: 100.0}
  - name: right
    motor: GM6020
    bus_id: 2
    spool_radius_m: 0.015
    direction: -1
    limits: {min_length_m: -0.25, max_length_m: 0.05, max_speed_m_s: 0.2, max_tension_n: 100.0}
# Real motors: each cable pays out 1 cm, then pulls in at 5 mm/s until it reads 2 N: taut on the
# straight arm, its zero (deploy/HARDWARE.md). The simulation starts straight and ignores this.
homing: {method: slack_to_taut, speed_m_s: 0.005, tension_n: 2.0, slack_m: 0.01, max_travel_m: 0.05}
safe_action: hold
watchdog_s: 0.5
telemetry_hz: 500
