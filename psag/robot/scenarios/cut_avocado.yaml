name: cut_avocado
task: cutting_avocado
description: >
  The left arm holds the avocado in a cup-shaped holder (its pit rigid inside the holder),
  sideways from the flange so the top stays free; the right arm cuts down around the pit with
  a knife mounted through its force/torque sensor.
arms:
  left:
    base: {pos: [0.0, 0.3, 0.0]}
    holds: avocado_holder
    q0: [0.1458, 0.7017, -0.3363, -2.1003, -1.5999, 1.8124, 2.7873]  # IK of start
    start: {pos: [0.5, 0.02, 0.12], rpy_deg: [0, 0, 90]}
  right:
    base: {pos: [0.0, -0.3, 0.0]}
    holds: knife
    q0: [0.2775, 0.0896, 0.2718, -1.8987, -0.0267, 1.9881, 0.5605]  # IK of start
    start: {pos: [0.5, 0.0, 0.32], rpy_deg: [180, 0, 0]}
tools:
  avocado_holder:
    mass: 0.25
    # Cup axis (tool z) along the sensor x axis, cup side 1 cm off the sensor face.
    mount: {pos: [0.0, 0.0, 0.055], rpy_deg: [0, 90, 0]}
    shapes:
      - {type: cup, radius: 0.045, half_height: 0.03, wall: 0.004}
      - {type: sphere, radius: 0.016, pos: [0.0, 0.0, 0.01]}  # the pit, at the avocado's centre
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
  avocado:
    material: avocado_flesh
    pose: {pos: [0.5, 0.02, 0.13]}   # resting on the holder's bottom
    shapes: [{type: sphere, radius: 0.036}]
