# Contact-current calibration of the 2-cable planar arm (the paper's Figure 3D): reach several times
# with NOTHING in the arm's way; the threshold is margin × the largest reaching-motor current seen
# (a line in the holding tension F1⁰ when the runs hold different F1⁰). The result goes into this
# run's variables and the device's calibration store (calibration/planar_arm.json, or
# $SPIROB_CALIBRATION_DIR), where octopus_grasp finds it.
#   spirob-fleet mission run missions/calibrate_contact.yaml --local
name: calibrate_contact
description: no-contact reaches of planar_arm → contact-current threshold in its calibration
steps:
  - type: activate
    devices: [planar_arm]
  - type: calibrate_contact
    device: planar_arm
    runs: 9            # F1⁰ spread over the F1⁰ the grasp can use
    # the paper sets its threshold at the largest no-contact current ("the maximum value of the
    # current is recorded as the robot is running without contact"); the step asks margin > 1, and
    # the profile threshold adds 0.02 A (10x the current noise). At 1.1 light free objects were pushed
    # without the current passing it (benchmarks/grasp_success.py --free)
    margin: 1.02
    target: {p_m: 0.3, alpha_rad: 0.3}   # the middle of the graspable area
    hold_cable: left
    reach_cable: right
    timeout_s: 120
  - type: safe
    devices: [planar_arm]
    action: relax
