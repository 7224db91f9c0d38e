# Cutting a cucumber on a board: the knife saws down through it at x = 0.03, pushes the cut-off
# end aside and lifts. Table top at z = 0, board top at z = 0.015. Units m, angles deg.
task: cutting_vegetable
camera: {eye: [0.26, -0.34, 0.3], target: [0.0, 0.0, 0.04], hfov_deg: 50}
sim_box: {lo: [-0.085, -0.04, 0.014], hi: [0.085, 0.04, 0.07]}
objects:
  - {name: table, kind: table, role: other}
  - {name: board, kind: board, role: receptacle, physics: static, pos: [0, 0, 0.015], friction: 0.8,
     size: {half: [0.15, 0.09], thickness: 0.015}}
  - {name: cucumber, kind: cucumber, role: object, physics: material, pos: [0, 0, 0.0355],
     size: {length: 0.15, radius: 0.02}, material: {preset: cucumber, E: 3.0e4, yield_stress: 1.5e3}}
  - {name: knife, kind: knife, role: tool, physics: tool, pos: [0.03, -0.01, 0.065], rpy_deg: [0, 0, 90],
     friction: 0.2}
  - {name: right_hand, kind: hand, label: hand, role: hand, grasps: knife, approach: [0.03, -0.08, 0.1]}
  - {name: mug, kind: mug, role: other, pos: [-0.2, 0.2, 0.045]}
  - {name: apple, kind: apple, role: other, pos: [0.22, 0.16, 0.035]}
script: {name: cut, tool: knife, approach: 0.2, bottom_z: 0.004, saw_amplitude: 0.012, strokes: 3,
         push: [0.018, 0, 0], lift: 0.06}
success: {check: pieces, body: cucumber, pieces: 2}
