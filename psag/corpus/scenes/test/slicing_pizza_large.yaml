# Novel instance for transfer/evaluation: a larger, thicker pizza with a stiffer crust.
task: slicing_pizza
camera: {eye: [0.26, -0.38, 0.32], target: [0.0, 0.0, 0.02], hfov_deg: 52}
sim_box: {lo: [-0.09, -0.085, 0.014], hi: [0.09, 0.085, 0.055]}
objects:
  - {name: table, kind: table, role: other, physics: static}
  - {name: board, kind: board, role: receptacle, physics: static, pos: [0, 0, 0.015], friction: 0.9,
     size: {half: [0.17, 0.14], thickness: 0.015}}
  - {name: pizza, kind: pizza, role: object, physics: material, pos: [0, 0, 0.0255],
     size: {radius: 0.075, thickness: 0.02}, material: {preset: pizza, E: 3.0e4, yield_stress: 2.0e3}}
  - {name: slicer, kind: slicer, role: tool, physics: tool, pos: [-0.125, 0.0, 0.09], friction: 0.3}
  - {name: right_hand, kind: hand, label: hand, role: hand, grasps: slicer, approach: [-0.05, -0.06, 0.1]}
  - {name: tomato_dec, kind: tomato, label: tomato, role: other, pos: [0.22, 0.18, 0.03]}
  - {name: bottle, kind: bottle, role: other, pos: [-0.2, 0.25, 0.0], color: [0.6, 0.35, 0.1]}
script: {name: slice, tool: slicer, approach: 0.2, radius: 0.045, bottom_z: 0.007, across: 0.25}
success: {check: pieces, body: pizza, pieces: 2}
