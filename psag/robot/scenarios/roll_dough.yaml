name: roll_dough
task: rolling_dough
description: >
  The right arm rolls dough flat on the board with a rolling pin mounted through its
  force/torque sensor (pin axis along world y); the left arm is parked.
arms:
  left:
    base: {pos: [0.0, 0.3, 0.0]}
    holds: null
    q0: [1.2, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785]
  right:
    base: {pos: [0.0, -0.3, 0.0]}
    holds: rolling_pin
    q0: [0.3177, 0.4568, 0.2202, -2.0930, -0.1683, 2.5301, 0.6553]  # IK of start
    start: {pos: [0.5, 0.0, 0.1], rpy_deg: [180, 0, 0]}
tools:
  rolling_pin:
    mass: 0.3
    mount: {pos: [0.0, 0.0, 0.07]}
    shapes:
      - {type: cylinder, radius: 0.025, half_height: 0.12, rpy_deg: [90, 0, 0]}
      - {type: box, half_extents: [0.01, 0.01, 0.02], pos: [0.0, 0.0, -0.045]}
fixtures:
  table:
    pose: {pos: [0.35, 0.0, -0.02]}
    shapes: [{type: box, half_extents: [0.5, 0.6, 0.02]}]
  board:
    pose: {pos: [0.5, 0.0, 0.01]}
    shapes: [{type: box, half_extents: [0.15, 0.15, 0.01]}]
objects:
  dough:
    material: dough
    pose: {pos: [0.5, 0.0, 0.035]}
    shapes: [{type: box, half_extents: [0.06, 0.06, 0.015]}]
