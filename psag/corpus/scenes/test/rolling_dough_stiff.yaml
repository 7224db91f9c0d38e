# Novel instance for transfer/evaluation: stiffer play dough (physics), smaller and blue (geometry, appearance).
task: rolling_dough
camera: {eye: [0.3, -0.36, 0.3], target: [0.0, 0.0, 0.03], hfov_deg: 50}
sim_box: {lo: [-0.085, -0.07, 0.014], hi: [0.085, 0.07, 0.075]}
objects:
  - {name: table, kind: table, role: other, physics: static}
  - {name: board, kind: board, role: receptacle, physics: static, pos: [0, 0, 0.015], friction: 0.9,
     size: {half: [0.16, 0.12], thickness: 0.015}}
  - {name: dough, kind: dough, role: object, physics: material, pos: [0, 0, 0.0345],
     size: {radius: 0.04, height: 0.038}, material: {preset: play_dough}, color: [0.3, 0.5, 0.9]}
  - {name: rolling_pin, kind: rolling_pin, role: tool, physics: tool, pos: [0, 0, 0.09], friction: 0.6,
     size: {radius: 0.024, half_length: 0.11}}
  - {name: right_hand, kind: hand, label: hand, role: hand, grasps: rolling_pin, approach: [0.0, 0.06, 0.1]}
  - {name: bowl_cup, kind: cup, label: cup, role: other, pos: [-0.22, 0.18, 0.05], color: [0.9, 0.88, 0.8]}
  - {name: bottle, kind: bottle, role: other, pos: [0.2, 0.22, 0.0]}
script: {name: roll, tool: rolling_pin, approach: 0.2, radius: 0.024, press_z: 0.055, stroke: 0.035}
success: {check: flatten, body: dough, min_reduction: 0.3}
