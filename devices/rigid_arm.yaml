# The rigid robot arm that carries the array gripper, as a pose device (Cartesian moves of its
# flange in ENU metres, inside a box workspace). A real arm's driver would be one more `backends`
# entry; `mount_sim` is the simulated one.
name: rigid_arm
kind: pose_mount
description: rigid 6-axis arm carrying the array gripper (simulated pose device)
backend: mount_sim
backends:
  mount_sim:
    workspace_min_m: [-0.6, -0.6, 0.05]
    workspace_max_m: [0.6, 0.6, 0.9]
    max_speed_m_s: 0.25
    max_angular_speed_rad_s: 1.5
    home_position_m: [0.3, 0.0, 0.5]
    home_quat_wxyz: [1.0, 0.0, 0.0, 0.0]   # the gripper hangs arms-down in this orientation (its sim frame)
safe_action: hold
watchdog_s: 1.0
telemetry_hz: 100
