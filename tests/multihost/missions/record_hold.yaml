# Record drone_arm for 10 s while it is driven and still (benchmarks/multihost.py: the log route's cost).
name: record_hold
fleet: mh
description: activate drone_arm, keep it driven for 10 s, safe
steps:
  - type: activate
    devices: [drone_arm]
  - type: wait
    duration_s: 10
  - type: safe
    devices: [drone_arm]
