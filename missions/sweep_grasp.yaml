# A free object beside the 2-cable planar arm (resting on the table, not held by a hand): the sweep
# grasp (spirob_fleet/mission/strategies/sweep.py). The octopus grasp's reach rolls the arm out onto
# the object and needs it to push back; a free object is pushed away instead. The sweep curls the
# straight arm tip first, so its coil rolls towards the base and sweeps the object into the curl.
# It needs the device's calibrated empty grasp, to tell a grasp from a sweep of nothing: run
#   spirob-fleet mission run missions/calibrate_contact.yaml --local
#   spirob-fleet mission run missions/sweep_grasp.yaml --local
name: sweep_grasp
# The box: pine at 500 kg/m³ (benchmarks/grasp_success.py DENSITY_KG_M3, USDA Wood Handbook) → 180 g;
# its friction 0.3 is the table's (scenes.TABLE_FRICTION: MuJoCo takes the larger of the two geoms').
description: planar_arm sweeps a free 60 mm box (pine, 180 g) resting beside it into its curl
scene:
  planar_arm:
    - {kind: box, name: block, size_m: [0.06, 0.06, 0.1], position_m: [0.22, 0.09, 0.05], mass_kg: 0.18,
       friction: 0.3, fixed: false}
steps:
  - type: activate
    devices: [planar_arm]
  - type: sweep_grasp
    name: sweep the block in
    device: planar_arm
    target: {object: block}      # where the simulation watches; the sweep itself does not aim
    hold_cable: left
    reach_cable: right
    timeout_s: 30
  - type: safe
    devices: [planar_arm]
    action: hold
