name: cut_vegetable
task: cutting_vegetable
description: >
  The right arm cuts a cucumber lying on the board with a knife mounted through its
  force/torque sensor; the left arm is parked.
arms:
  left:
    base: {pos: [0.0, 0.3, 0.0]}
    holds: null
    q0: [1.2, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785]
  right:
    base: {pos: [0.0, -0.3, 0.0]}
    holds: knife
    q0: [0.1332, 0.2324, 0.4243, -2.0514, -0.1264, 2.2596, -0.9404]  # IK of start
    start: {pos: [0.5, 0.0, 0.2], rpy_deg: [180, 0, 90]}
tools:
  knife:
    mass: 0.18
    mount: {pos: [0.0, 0.0, 0.10]}
    shapes:
      - {type: box, half_extents: [0.07, 0.001, 0.03]}
      - {type: box, half_extents: [0.015, 0.008, 0.025], pos: [0.0, 0.0, -0.05]}
fixtures:
  table:
    pose: {pos: [0.35, 0.0, -0.02]}
    shapes: [{type: box, half_extents: [0.5, 0.6, 0.02]}]
  board:
    pose: {pos: [0.5, 0.0, 0.01]}
    shapes: [{type: box, half_extents: [0.12, 0.1, 0.01]}]
objects:
  cucumber:
    material: cucumber
    pose: {pos: [0.5, 0.0, 0.04], rpy_deg: [90, 0, 0]}
    shapes: [{type: cylinder, radius: 0.02, half_height: 0.07}]
