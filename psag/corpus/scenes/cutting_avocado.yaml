# Cutting an avocado round its pit: the left hand holds the avocado up by its +y side, its palm
# pressed into the soft flesh so that it grips that half; the knife, tip down and edge towards +x,
# is stabbed in from the top until its tip nears the pit, circles the pit once edge first in the
# plane y = 0, and is pulled out; then the left hand pulls its half off the pit along +y, as a
# person opens a cut avocado. The pit is a static obstacle at the avocado's centre; its friction
# is moderate, so that the pulled half slides off it rather than tearing at the palm. The box
# reaches far enough in +y for the pulled half (its sides stay within 0.16 m, so the cell size
# is that of the profile's res). The other half, freed, slides off the pit and comes to rest on
# the box's floor (z = 0.1), which lies above the board. Units m, angles deg.
task: cutting_avocado
camera: {eye: [0.22, -0.36, 0.34], target: [0.0, 0.0, 0.15], hfov_deg: 58}
sim_box: {lo: [-0.08, -0.06, 0.1], hi: [0.08, 0.1, 0.24]}
objects:
  - {name: table, kind: table, role: other}
  - {name: board, kind: board, role: other, pos: [0, 0, 0.015], size: {half: [0.15, 0.1], thickness: 0.015}}
  - {name: avocado, kind: avocado, role: object, physics: material, pos: [0, 0, 0.17],
     size: {length: 0.1, radius: 0.033}, material: {preset: avocado_flesh, yield_stress: 6.0e3}, exclude: [pit]}
  - {name: pit, kind: pit, role: other, physics: static, pos: [0, 0, 0.17], size: {axes: [0.023, 0.016, 0.017]},
     friction: 1.5}
  - {name: left_hand, kind: hand, label: hand, role: receptacle, physics: tool, pos: [-0.01, 0.0005, 0.17],
     rpy_deg: [90, -90, 0], closure: 0.3, size: {grasp_radius: 0.0235}, friction: 5.0}
  - {name: knife, kind: knife, role: tool, physics: tool, pos: [0.0, 0.0, 0.255], rpy_deg: [0, -90, 0],
     friction: 0.0, size: {blade_length: 0.065, blade_height: 0.025, handle_length: 0.085}}
  - {name: right_hand, kind: hand, label: hand, role: hand, grasps: knife, approach: [0.05, -0.05, 0.08]}
  - {name: apple, kind: apple, role: other, pos: [0.2, 0.17, 0.035], color: [0.5, 0.75, 0.2]}
script: {name: orbit, tool: knife, approach: 0.15, center: [0, 0, 0.17], axis: [0, 1, 0], insert_z: 0.2215, pit_axes: [0.023, 0.017],
         pull: {hand: left_hand, offset: [0, 0.055, 0], share: 0.35}}
success: {check: pieces, body: avocado, pieces: 2, avoid: {tool: knife, obstacle: pit}}
