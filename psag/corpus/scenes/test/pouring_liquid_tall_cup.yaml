# Novel instance for transfer/evaluation: cola into a narrower, taller glass; a taller carton.
task: pouring_liquid
camera: {eye: [0.28, -0.42, 0.3], target: [0.02, 0.0, 0.09], hfov_deg: 55}
sim_box: {lo: [-0.075, -0.045, 0.002], hi: [0.125, 0.045, 0.25]}
objects:
  - {name: table, kind: table, role: other, physics: static, friction: 0.5}
  - {name: cup, kind: cup, role: receptacle, physics: static, pos: [0.07, 0, 0.06],
     size: {radius: 0.038, half_height: 0.06, wall: 0.008}, color: [0.8, 0.85, 0.9]}
  - {name: carton, kind: carton, role: tool, physics: tool, pos: [0.0, 0, 0.16], friction: 0.2,
     size: {half: [0.032, 0.032, 0.08], wall: 0.008}, color: [0.95, 0.85, 0.3]}
  - {name: water, kind: liquid, role: object, physics: material, fills: carton,
     size: {level: 0.5}, material: {preset: cola, E: 2.0e4}, color: [0.35, 0.18, 0.08]}
  - {name: right_hand, kind: hand, label: hand, role: hand, grasps: carton, approach: [-0.1, -0.04, 0.05]}
  - {name: apple, kind: apple, role: other, pos: [0.2, 0.2, 0.035]}
  - {name: mug, kind: mug, role: other, pos: [-0.25, 0.15, 0.045], color: [0.3, 0.6, 0.3]}
script: {name: pour, tool: carton, approach: 0.15, lip_over_cup: [0.05, 0.0, 0.135], tilt_deg: 125}
success: {check: pour, body: water, receptacle: cup, supports: {table: 0.0}, rest_height: 0.015,
          min_in: 0.95, max_on_table: 0.05}
