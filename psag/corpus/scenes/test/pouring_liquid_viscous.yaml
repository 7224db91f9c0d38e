# Novel instance for transfer/evaluation: viscous yogurt (physics), a wider green cup (geometry, appearance).
task: pouring_liquid
camera: {eye: [0.28, -0.42, 0.3], target: [0.02, 0.0, 0.09], hfov_deg: 55}
sim_box: {lo: [-0.075, -0.045, 0.002], hi: [0.125, 0.045, 0.22]}
objects:
  - {name: table, kind: table, role: other, physics: static, friction: 0.5}
  - {name: cup, kind: cup, role: receptacle, physics: static, pos: [0.08, 0, 0.045],
     size: {radius: 0.052, half_height: 0.045, wall: 0.008}, color: [0.3, 0.7, 0.4]}
  - {name: carton, kind: carton, role: tool, physics: tool, pos: [0.0, 0, 0.13], friction: 0.2,
     size: {half: [0.035, 0.035, 0.065], wall: 0.008}}
  - {name: water, kind: liquid, role: object, physics: material, fills: carton,
     size: {level: 0.5}, material: {preset: yogurt, E: 2.0e4}, color: [0.96, 0.95, 0.9]}
  - {name: right_hand, kind: hand, label: hand, role: hand, grasps: carton, approach: [-0.1, -0.04, 0.05]}
  - {name: apple, kind: apple, role: other, pos: [0.2, 0.2, 0.035]}
  - {name: mug, kind: mug, role: other, pos: [-0.25, 0.15, 0.045], color: [0.3, 0.6, 0.3]}
script: {name: pour, tool: carton, approach: 0.15, lip_over_cup: [0.05, 0.0, 0.135], tilt_deg: 125}
success: {check: pour, body: water, receptacle: cup, supports: {table: 0.0}, rest_height: 0.015,
          min_in: 0.95, max_on_table: 0.05}
