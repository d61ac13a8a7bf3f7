# The real twin of configs/yumi_sim.yaml: only the driver sections (and cell_id) differ.
# Arm: EGM streaming (PickcellEGM.mod in T_ROB_R), gripper: PickcellGripper.mod in a background
# task, both in drivers/real/rapid/; camera: RealSense. Install: pip install 'pickcell[yumi,realsense]'.
# YuMi's right arm on the table with a smaller pick bin and place bin in its short reach; the
# camera hangs 0.85 m above the table, clear of YuMi's raised elbow. The pick bin sits out to the
# arm's right, clear of the shoulder's singularity (configs/yumi_sim.yaml says why).
cell_id: yumi-real
seed: 0

layout:
  table_size: [1.6, 1.6, 0.05]      # [m], top at z = 0
  table_center: [0.3, 0.0]
  pick_bin:
    center: [0.24, -0.42]           # [m]
    inner_size: [0.26, 0.22]        # [m]
    wall_height: 0.07               # [m]
  place_bin:
    center: [0.30, -0.17]
    inner_size: [0.18, 0.16]
    wall_height: 0.07
  obstacles:
    # Camera mount (a Kinect-sized body) just above the camera's optical centre.
    - center: [0.24, -0.42, 0.89]
      size: [0.28, 0.08, 0.06]

camera:
  driver: realsense
  width: 640
  height: 480
  fps: 30
  hand_eye:                         # the colour optical frame in YuMi's base frame (calibrate yours)
    xyz: [0.19, -0.42, 0.85]
    rpy: [3.141592653589793, 0.0, -1.5707963267948966]
  robot_base:                       # must equal arm.base_xyz / base_rpy
    xyz: [0.05, 0.0, 0.0]
    rpy: [0.0, 0.0, 0.0]

arm:
  driver: yumi_egm
  host: 192.168.125.1               # the IRC5's service port
  egm_port: 6511
  base_xyz: [0.05, 0.0, 0.0]
  base_rpy: [0.0, 0.0, 0.0]
  speed_scaling: 0.1                # trajectories run 10x slower until you raise this

gripper:
  driver: yumi_smartgripper
  host: 192.168.125.1
  task: T_GRIP_R


# The real drivers end every trajectory at rest (the YuMi's EGM waits to settle), so no segment
# hands over to the next in motion here (docs/motion.md).
motion:
  blend_speed_m_s: 0.0
  safe_height_m: 0.30               # the highest transfer; YuMi's carried objects clear the rims lower when they can
  place_height_m: 0.12

controller:
  arm_radius_m: 0.08                # YuMi's links are thick for its size

# A wall drag (perception/push.py) presses the closed fingertips a few millimetres into an
# object's top: a stiff, position-controlled arm should not do that on hardware unless its
# pads or a force mode give, so it is off here; floor-level pushes stay on (docs/controller.md).
perception:
  push:
    drag_press_m: 0.0
