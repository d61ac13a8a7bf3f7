# The real twin of configs/ur5_sim.yaml: a UR5 (ur_rtde) with a Robotiq 2F-85 on its URCap and
# an Intel RealSense over the pick bin. Only the driver sections (and cell_id) differ from the
# sim config (tests/drivers/real/test_configs.py keeps it so). Install: pip install 'pickcell[ur,realsense]'.
# World frame: table top at z = 0, robot base at the origin, x away from the robot.
cell_id: ur5-real
seed: 0

layout:
  table_size: [1.6, 1.6, 0.05]      # [m], top at z = 0
  table_center: [0.3, 0.0]
  pick_bin:
    center: [0.45, -0.25]           # [m]
    inner_size: [0.40, 0.30]        # [m]
    wall_height: 0.10               # [m]
  place_bin:
    center: [0.45, 0.30]
    inner_size: [0.30, 0.25]
    wall_height: 0.10
  obstacles:
    # Camera mount (a Kinect-sized body) just above the camera's optical centre.
    - center: [0.45, -0.25, 0.84]
      size: [0.28, 0.08, 0.06]

camera:
  driver: realsense
  serial: null                      # the first RealSense found; set it when several are plugged in
  width: 640
  height: 480
  fps: 30
  # Hand-eye calibration (eye-to-hand): the colour optical frame in the robot base frame, from
  # e.g. OpenCV calibrateHandEye with a board on the flange. Replace with your cell's result.
  hand_eye:
    xyz: [0.45, -0.25, 0.80]
    rpy: [3.141592653589793, 0.0, -1.5707963267948966]
  robot_base:                       # must equal arm.base_xyz / base_rpy
    xyz: [0.0, 0.0, 0.0]
    rpy: [0.0, 0.0, 0.0]

arm:
  driver: ur_rtde
  host: 192.168.1.10                # the UR controller
  robot: ur5
  base_xyz: [0.0, 0.0, 0.0]
  base_rpy: [0.0, 0.0, 0.0]
  control_rate_hz: 125              # CB3; 500 on e-series
  speed_scaling: 0.1                # the speed slider on first connection: raise it on the pendant
  workspace:                        # the TCP never leaves this box (world frame) [m]
    min_xyz: [0.05, -0.55, 0.0]
    max_xyz: [0.85, 0.55, 0.75]

gripper:
  driver: robotiq_urcap
  host: 192.168.1.10                # the Robotiq URCap serves port 63352 on the UR controller
  max_width_m: 0.085


# A wall drag (perception/push.py) presses the closed fingertips a few millimetres into an
# object's top: a stiff, position-controlled arm should not do that on hardware unless its
# pads or a force mode give, so it is off here; floor-level pushes stay on (docs/controller.md).
perception:
  push:
    drag_press_m: 0.0

# The real drivers end every trajectory at rest (ur_rtde's servoStop; the YuMi's EGM waits to
# settle), so no segment hands over to the next in motion here (docs/motion.md).
motion:
  blend_speed_m_s: 0.0
