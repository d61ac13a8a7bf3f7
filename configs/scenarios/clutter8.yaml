# 8 random objects tipped out of a box into the pick bin, cleared until the bin is empty or three
# consecutive attempts fail: the thesis's experiment 2 (seed 001), repeatable in simulation.
name: clutter8
description: 8 random objects of the three shape classes dropped into the pick bin
paper:
  source: seed 001 (Grasp-RCNN thesis), experiment 2, real UR5 + Robotiq 2F-85
  success_rate: 0.810
  completion_rate: 0.846
scene:
  kind: pile
  objects: 8
  drop_height: 0.12                 # above the bin floor [m]; each next object 5 cm higher
object_set:
  # The thesis's classes: boxes, round/cylindrical, complex. Sizes are the longest side [m].
  - {kind: box, size_m: [0.035, 0.10], height_m: [0.02, 0.06]}
  - {kind: cylinder, size_m: [0.035, 0.10], weight: 0.75}
  - {kind: sphere, size_m: [0.035, 0.075], weight: 0.25}
  - kind: pybullet_data
    names: [duck_vhacd.urdf, teddy_vhacd.urdf, lego/lego.urdf, objects/mug.urdf]
    size_m: [0.035, 0.10]
    weight: 0.4
  - kind: pybullet_data             # pybullet's procedurally generated objects
    names: ["random_urdfs/*/*.urdf"]
    size_m: [0.035, 0.10]
    weight: 0.6
camera:
  noise: {enabled: true}            # Kinect-v1-like depth noise, shadows, dropout
  calibration_error:                # a hand-eye calibration 2 mm and 0.2 degrees off
    translation_m: [0.002, -0.001, 0.0]
    rotation_rad: [0.0, 0.0, 0.0035]
seeds: {start: 1000, count: 20}
robots:                             # sim configs the suite applies to (relative to this file)
  ur5: ../ur5_sim.yaml
  baxter: ../baxter_sim.yaml
  yumi: ../yumi_sim.yaml
