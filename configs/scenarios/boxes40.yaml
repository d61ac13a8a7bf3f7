# 40 similar boxes packed in one or two layers: the thesis's experiment 3 (seed 001).
name: boxes40
description: 40 similar boxes (55 x 40 x 30 mm +-2 %) in two layers with holes
paper:
  source: seed 001 (Grasp-RCNN thesis), experiment 3, real UR5 + Robotiq 2F-85
  success_rate: 0.875
  completion_rate: 0.471
  note: (8 of 17 scenes; 8.7 boxes on average before a failure)
scene:
  kind: packed
  objects: 40
  box_size: [0.055, 0.04, 0.03]     # extents [m]; each box varies by +-2 %
  # Two layers of 20 on a 5 x 5 grid: each layer leaves 5 random cells empty, as the thesis's
  # heaps had holes; 8-16 mm between neighbours, so fingers fit at holes and at the border.
  packed_layers: 2
  packed_gap_m: [0.008, 0.016]
camera:
  noise: {enabled: true}
  calibration_error:
    translation_m: [0.002, -0.001, 0.0]
    rotation_rad: [0.0, 0.0, 0.0035]
seeds: {start: 3000, count: 17}
robot_scene:
  # YuMi's pick bin (0.26 x 0.22 m) holds two 4 x 4 layers of smaller boxes: 24 boxes of
  # 45 x 30 x 25 mm, with the same holes and gaps, is the most its bin and 70 mm gripper allow.
  yumi:
    objects: 24
    box_size: [0.045, 0.03, 0.025]
