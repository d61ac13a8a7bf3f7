# Every fault the sim drivers can inject, each in its own UR5 scene: the report says per fault the
# state the cell ends in, the time from the fault to the controller's stop of the arm, whether
# the journal is complete and whether the report recomputes from it (docs/reliability.md).
# A fault fires when the cell enters `phase` during attempt `at_attempt`, or during the first
# later attempt that gets there when that one ended before it (a slip before the transfer); no
# phase: as that attempt begins.
name: faults
description: injected device faults, one per UR5 scene; every one must end safe
scene:
  kind: pile
  objects: 4
object_set:
  - {kind: box, size_m: [0.04, 0.08], height_m: [0.03, 0.05]}
  - {kind: cylinder, size_m: [0.04, 0.07]}
camera:
  noise: {enabled: true}
seeds: {start: 4000, count: 3}          # CI runs the first (tests/scenarios/test_faults.py)
robots:
  ur5: ../ur5_sim.yaml
faults:
  - {name: camera dropout burst (2 frames), kind: camera_dropout, at_attempt: 2, frames: 2}
  - {name: camera NaN frames, kind: camera_nan, at_attempt: 2, frames: 10}
  - {name: camera frozen, kind: camera_frozen, at_attempt: 2, frames: 10}
  - {name: camera frames 2 s late, kind: camera_delay, at_attempt: 2, frames: 10, delay_s: 2.0}
  - {name: camera error, kind: camera_error, at_attempt: 2, phase: transfer}
  - {name: protective stop in transfer, kind: arm_protective_stop, at_attempt: 1, phase: transfer}
  - {name: protective stop in approach, kind: arm_protective_stop, at_attempt: 2, phase: approach}
  - {name: arm link lost in lift, kind: arm_error, at_attempt: 1, phase: lift}
  - {name: gripper does not close, kind: gripper_no_close, at_attempt: 1}
  - {name: gripper width reads 20 mm wide, kind: gripper_wrong_width, at_attempt: 1, width_offset_m: 0.02}
  - {name: gripper error at close, kind: gripper_error, at_attempt: 1, phase: grasp}
  - {name: bus lost in transfer, kind: bus_loss, at_attempt: 1, phase: transfer}
