name: pour_liquid
task: pouring_liquid
description: >
  The right arm holds an open carton of liquid sideways from its flange (carton upright at the
  start) and pours into the cup standing beside it (+y) by rolling the flange about world x; the left arm is parked.
arms:
  left:
    base: {pos: [0.0, 0.3, 0.0]}
    holds: null
    q0: [1.2, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785]
  right:
    base: {pos: [0.0, -0.3, 0.0]}
    holds: carton
    q0: [0.3475, -0.0287, 0.3185, -2.6330, -2.3959, 1.9890, 2.7940]  # IK of start
    start: {pos: [0.45, -0.06, 0.28], rpy_deg: [0, 0, 180]}
tools:
  carton:
    mass: 0.12
    # Carton axis (tool z) along the sensor x axis; the sensor faces the carton's side.
    mount: {pos: [0.0, 0.0, 0.04], rpy_deg: [0, 90, 0]}
    shapes:
      - {type: cup, radius: 0.035, half_height: 0.09, wall: 0.003}
fixtures:
  table:
    pose: {pos: [0.35, 0.0, -0.02]}
    shapes: [{type: box, half_extents: [0.5, 0.6, 0.02]}]
  cup:
    pose: {pos: [0.45, 0.06, 0.05]}
    shapes: [{type: cup, radius: 0.04, half_height: 0.05, wall: 0.003}]
    cavity: {type: cylinder, radius: 0.037, half_height: 0.047, pos: [0.0, 0.0, 0.003]}
objects:
  liquid:
    material: water
    pose: {pos: [0.45, -0.06, 0.25]}
    shapes: [{type: cylinder, radius: 0.03, half_height: 0.05}]
