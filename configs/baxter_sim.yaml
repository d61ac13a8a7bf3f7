# Baxter's left arm over the same table and pick bin as the UR5 cell (camera 1.0 m up, clear of
# Baxter's elbow); the place bin sits nearer
# Baxter's left side, inside its reach. Baxter's base frame (torso) stands 0.15 m above the table top.
cell_id: baxter-sim
seed: 0

layout:
  table_size: [1.6, 1.6, 0.05]      # [m], top at z = 0
  table_center: [0.3, 0.0]
  pick_bin:
    center: [0.45, -0.25]           # [m]
    inner_size: [0.40, 0.30]        # [m]
    wall_height: 0.10               # [m]
  place_bin:
    center: [0.25, 0.20]
    inner_size: [0.26, 0.22]
    wall_height: 0.10
  obstacles:
    # Camera mount (a Kinect-sized body) just above the camera's optical centre.
    - center: [0.45, -0.25, 1.04]
      size: [0.28, 0.08, 0.06]

world:
  driver: sim_world
  time_step: 0.004166666666666667   # 240 Hz physics [s]
  scene:
    kind: pile                      # single | pile | packed
    objects: 8
    classes: [box, round, complex]
    size_range: [0.03, 0.08]        # longest side of an object [m]

camera:
  driver: sim_kinect
  width: 640
  height: 480
  horizontal_fov_deg: 57.0          # Kinect v1 colour FOV 57 x 43 degrees
  pose:
    # Optical frame: z down onto the bin, image "down" towards the robot.
    xyz: [0.45, -0.25, 1.00]
    rpy: [3.141592653589793, 0.0, -1.5707963267948966]
  noise:
    enabled: true
    dropout_rate: 0.002
  calibration_error:
    translation_m: [0.0, 0.0, 0.0]
    rotation_rad: [0.0, 0.0, 0.0]

arm:
  driver: sim_arm
  robot: baxter
  base_xyz: [-0.15, -0.55, 0.15]
  base_rpy: [0.0, 0.0, 0.0]

gripper:
  driver: sim_gripper
  force_n: 35.0

