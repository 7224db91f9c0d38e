name: slice_pizza
task: slicing_pizza
description: >
  The right arm slices a pizza on the board with a pizza wheel mounted through its
  force/torque sensor (wheel axis along world y, cutting along x); the left arm is parked.
arms:
  left:
    base: {pos: [0.0, 0.3, 0.0]}
    holds: null
    q0: [1.2, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785]
  right:
    base: {pos: [0.0, -0.3, 0.0]}
    holds: slicer
    q0: [0.3375, 0.2294, 0.2931, -2.3968, -0.1292, 2.6096, 0.7352]  # IK of start
    start: {pos: [0.4, 0.0, 0.1], rpy_deg: [180, 0, 0]}
tools:
  slicer:
    mass: 0.15
    mount: {pos: [0.0, 0.0, 0.09]}
    shapes:
      - {type: cylinder, radius: 0.045, half_height: 0.002, rpy_deg: [90, 0, 0]}
      - {type: box, half_extents: [0.006, 0.006, 0.02], pos: [0.0, 0.0, -0.065]}
fixtures:
  table:
    pose: {pos: [0.35, 0.0, -0.02]}
    shapes: [{type: box, half_extents: [0.5, 0.6, 0.02]}]
  board:
    pose: {pos: [0.5, 0.0, 0.01]}
    shapes: [{type: box, half_extents: [0.15, 0.15, 0.01]}]
objects:
  pizza:
    material: pizza
    pose: {pos: [0.5, 0.0, 0.026]}
    shapes: [{type: cylinder, radius: 0.08, half_height: 0.006}]
