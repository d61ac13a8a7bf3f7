# The default cell: a UR5 beside a table with a pick bin and a place bin, an overhead
# Kinect-like camera 0.80 m above the table looking straight down at the pick bin.
# World frame: table top at z = 0, robot base at the origin, x away from the robot.
cell_id: ur5-sim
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

world:
  driver: sim_world
  time_step: 0.004166666666666667   # 240 Hz physics [s]
  scene:
    kind: pile                      # single | pile | packed
    objects: 8
    classes: [box, round, complex]
    size_range: [0.035, 0.10]       # longest side of an object [m]

camera:
  driver: sim_kinect
  width: 640
  height: 480
  horizontal_fov_deg: 57.0          # Kinect v1 colour FOV 57 x 43 degrees
  pose:
    # Optical frame: z down onto the bin, image "down" towards the robot.
    xyz: [0.45, -0.25, 0.80]
    rpy: [3.141592653589793, 0.0, -1.5707963267948966]
  noise:
    enabled: true
    dropout_rate: 0.002
  calibration_error:
    translation_m: [0.0, 0.0, 0.0]
    rotation_rad: [0.0, 0.0, 0.0]

arm:
  driver: sim_arm
  robot: ur5
  base_xyz: [0.0, 0.0, 0.0]
  base_rpy: [0.0, 0.0, 0.0]

gripper:
  driver: sim_gripper
  force_n: 60.0

