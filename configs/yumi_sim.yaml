# YuMi's right arm on the table with a smaller pick bin and place bin in its short reach; the
# camera hangs 0.85 m above the table, clear of YuMi's raised elbow. The pick bin sits out to the
# arm's right, where every grasp `cell check` plans in it (vertical at any yaw, tilted up to 25
# degrees towards its centre at the walls and corners) has its approach and lift clear of the
# shoulder's singularity; the place bin sits nearer the robot.
cell_id: yumi-sim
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

world:
  driver: sim_world
  time_step: 0.004166666666666667   # 240 Hz physics [s]
  scene:
    kind: pile                      # single | pile | packed
    objects: 8
    classes: [box, round, complex]
    size_range: [0.03, 0.07]        # longest side of an object [m]

camera:
  driver: sim_kinect
  width: 640
  height: 480
  horizontal_fov_deg: 57.0          # Kinect v1 colour FOV 57 x 43 degrees
  pose:
    # Optical frame: z down onto the bin, image "down" towards the robot.
    xyz: [0.24, -0.42, 0.85]
    rpy: [3.141592653589793, 0.0, -1.5707963267948966]
  noise:
    enabled: true
    dropout_rate: 0.002
  calibration_error:
    translation_m: [0.0, 0.0, 0.0]
    rotation_rad: [0.0, 0.0, 0.0]

arm:
  driver: sim_arm
  robot: yumi
  base_xyz: [0.05, 0.0, 0.0]
  base_rpy: [0.0, 0.0, 0.0]

gripper:
  driver: sim_gripper
  force_n: 20.0                     # the smart gripper's maximum


motion:
  safe_height_m: 0.30               # the highest transfer; YuMi's carried objects clear the rims lower when they can
  place_height_m: 0.12

controller:
  arm_radius_m: 0.08                # YuMi's links are thick for its size
