# The octopus-inspired grasp of the 2-cable planar arm (the paper's Figure 3): packing, reaching
# with F1⁰ = −c1·p + c2·α + c0 on the holding cable, contact from the reaching motor's current,
# wrapping (the holding torque ramped to zero), grasping, and a hold check.
#   spirob-fleet mission run missions/octopus_grasp.yaml --local
# `contact_current_a` is a single threshold picked by hand from no-contact reaches of this arm in
# simulation (it clears their current up to this object's contact pull at this F1⁰). Delete it to
# use the device's calibration store instead (calibration/planar_arm.json, written by
# missions/calibrate_contact.yaml): a threshold per pull and F1⁰, more sensitive and safer.
# Over the arm's whole graspable area, F1⁰ is better read from its Figure 3C map than from the
# linear rule (15 N in the middle of the map, 20–30 N towards the base and its upper edge, 5–10 N at
# its far edge), and with a map a grasp the cables say missed is tried again at the next F1⁰ it gives:
# store the map in the calibration with `python benchmarks/graspable_area.py --save-calibration calibration --no-run`
# and give the step the object's size (`object_size_m`, as a camera estimates it).
name: octopus_grasp
description: planar_arm reaches, wraps and grasps a 50 mm cylinder (held in place, as handed by a person)
scene:
  planar_arm:
    - {kind: cylinder, name: cup, diameter_m: 0.05, height_m: 0.1, position_m: [0.345, 0.1, 0.05], fixed: true}
steps:
  - type: activate
    devices: [planar_arm]
  - type: octopus_grasp
    name: grasp the cup
    device: planar_arm
    target: {object: cup}        # its position from the scene, as a camera would give it
    hold_cable: left
    reach_cable: right
    contact_current_a: 0.35 A
    wrap_time_s: 1.5
    grasp_tension_n: 30 N
    timeout_s: 40
  - type: safe
    devices: [planar_arm]
    action: hold
