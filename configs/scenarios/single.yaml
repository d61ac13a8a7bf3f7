# One object at a random pose per scene: the thesis's experiment 1 (seed 001).
name: single
description: one random object of the three shape classes per scene, random pose
paper:
  source: seed 001 (Grasp-RCNN thesis), experiment 1, real UR5 + Robotiq 2F-85
  success_rate: 0.897
  note: (35 objects x ~20 placements; completion not reported)
scene:
  kind: single
object_set:
  - {kind: box, size_m: [0.035, 0.10], height_m: [0.02, 0.06]}
  - {kind: cylinder, size_m: [0.035, 0.10], weight: 0.75}
  - {kind: sphere, size_m: [0.035, 0.075], weight: 0.25}
  - kind: pybullet_data
    names: [duck_vhacd.urdf, teddy_vhacd.urdf, lego/lego.urdf, objects/mug.urdf]
    weight: 0.4
  - kind: pybullet_data
    names: ["random_urdfs/*/*.urdf"]
    weight: 0.6
camera:
  noise: {enabled: true}
  calibration_error:
    translation_m: [0.002, -0.001, 0.0]
    rotation_rad: [0.0, 0.0, 0.0035]
seeds: {start: 2000, count: 20}
