# PSAG parameters: one section per stage, loaded into a frozen typed config (psag/config.py).
# `profile` picks an entry of `profiles`, deep-merged over the sections; the `profile` argument
# of load_config or the environment variable PSAG_PROFILE overrides this choice.
profile: default

corpus:
  # one entry per demonstration video: a scene spec (psag/corpus/scenes/<name>.yaml or a path),
  # the clip length and the seed of its geometry, appearance and camera wobble
  videos:
    cutting_avocado:
      scene: cutting_avocado
      seconds: 3.0
      seed: 0
    cutting_vegetable:
      scene: cutting_vegetable
      seconds: 3.0
      seed: 0
    pouring_liquid:
      scene: pouring_liquid
      seconds: 3.0
      seed: 0
    rolling_dough:
      scene: rolling_dough
      seconds: 3.0
      seed: 0
    slicing_pizza:
      scene: slicing_pizza
      seconds: 3.0
      seed: 0
  render:
    width: 320
    height: 240
    fps: 20.0
    hfov_deg: 58.0
    shake_m: 0.004
    shake_deg: 0.6
    contact_sheet_frames: 4
  sim:
    res: 40
    particles: 9000
    dt: 0.0005  # upper bound (CFL may lower it)
    steps_per_frame: 1
    device: cpu
  gt:
    contact_threshold_m: 0.004
    link_cells: 1.8
    piece_min_fraction: 0.04
    surface_samples: 2000

robot:
  plant_dt: 0.001          # Drake discrete step [s]
  control_dt: 0.002        # hybrid controller and Drake <-> MPM exchange period [s]
  mpm_dt_max: 0.0005       # MPM substeps per exchange = ceil(control_dt / min(this, CFL))
  k1: 1.0                  # equation 2: p_cmd = k1 p_sim + k2 (f_measured - f_sim)
  k2:  # compliance per world axis [m/N]
  - 0.0
  - 0.0
  - 0.003
  force_filter_tau: 0.02   # low-pass of the measured force [s]
  max_force_offset: 0.03   # bound on k2 (f - f_sim) per axis [m]
  force_limit: 60.0        # |f| that stops the arm (backs off and holds) [N]
  kp: 900.0                # joint PD(+I) of the inverse-dynamics controller
  kd: 60.0
  ki: 200.0
  ik_position_tol: 0.0002
  ik_angle_tol_deg: 0.2
  ik_min_distance: 0.01    # clearance kept between the arms by pose IK [m]
  ik_restarts: 12
  diff_ik_velocity_scale: 0.8
  sensor_thickness: 0.035
  meshcat_fps: 30.0

graph:
  source: depth              # depth: the depth stage's depth + perceive's masks; gt: the corpus's depth and masks
  compare_source: gt         # also built into data/graph_gt/ (metrics beside the source's): the cost of perception
  levels: 3                  # interaction levels kept below the hand (hand -> tool -> object -> receptacle)
  contact_threshold_m: 0.006 # min point-cloud distance under which two objects touch
  motion_threshold_m: 0.005  # an object whose points move more than this is dynamic (passes interaction on)
  motion_noise_factor: 7.0   # ... and more than this many times its own frame-to-frame jitter (perceived clouds)
  contact_min_frames: 3      # a contact carries interaction only if it lasts this many frames ...
  contact_gap_frames: 1      # ... consecutive but for gaps of at most this many frames (a distance flickering about the threshold)
  support_label: table       # the perceived track whose plane anchors the depth source (table at z = 0)
  region_sigma_m: 0.004      # Gaussian smoothing of the contact region
  region_cutoff: 0.2
  voxel_m: 0.003
  min_points: 15
  min_subtask_frames: 2
  icp_max_distance_m: 0.01
  icp_iterations: 40
  retrieval_frames: 5
  key_frames: 3

shapes:  # helper stage of graph: the procedural shape library and its encoder
  dir: data/shapes/default   # the stage's output, one folder per profile (graph reads it)
  library:
    per_category: 12
    seed: 7919
    surface_points: 1024
    min_corpus_chamfer_m: 0.001
  # trained on views like perceived depth gives (noise along the viewing rays, a few flying points): 5 min here
  encoder:
    points: 128
    embed_dim: 64
    epochs: 50
    views_per_shape: 10
    batch: 64
    lr: 0.002
    noise_m: 0.002
    depth_noise_m: 0.006
    outlier_fraction: 0.05
    seed: 0
    threads: 1

vision:  # helper stage of perceive: randomised training scenes and the depth and instance networks
  dir: data/vision/default   # the stage's output, one folder per profile (the learned backend reads it)
  dataset:
    scenes: 200              # training layouts, seeds from `seed` on (validation: seed + 1000000 on)
    val_scenes: 15
    views: 4                 # camera views (images) of every layout
    seed: 104729
    width: 160               # the networks' working size (videos are resized to this width)
    height: 120
    supersample: 2
    hfov_deg:
    - 40.0
    - 70.0
    near_copy_layout_m: 0.05
    near_copy_camera_m: 0.08
  nets:
    depth_channels:
    - 16
    - 32
    - 64
    - 96
    seg_channels:
    - 16
    - 32
    - 64
    - 96
  train:
    epochs: 6
    batch: 8
    lr: 0.002
    offset_weight: 1.0
    seed: 0
    threads: 1
  group:
    min_area_frac: 0.0004
    min_prob: 0.4
    peak_radius_px: 6.0
    merge_spread: 1.5

perceive:
  # oracle: the corpus ground truth through the error model below (an upper bound; refuses a video
  # without ground truth); models: ZoeDepth + Grounding DINO + SAM from perceive.models.weights_dir
  backend: oracle
  seed: 0
  prompts: {}                # per-video prompt overrides, e.g. {cutting_avocado: "knife. avocado. hand."}; else its prompt.txt
  oracle:
    seed: 0
    # per-frame depth scale drift (log std, AR(1) correlation in frames) and shift, smooth distortion, noise:
    # about what ZoeDepth shows frame to frame on real video (AbsRel ~0.1)
    depth_error:
      scale_sigma: 0.08
      scale_corr_frames: 2.0
      shift_sigma_m: 0.02
      distortion_sigma: 0.04
      distortion_cells: 5
      distortion_drift: 0.1
      noise_sigma: 0.01
      edge_blur_px: 1.0
    detection_error:
      boundary_jitter_px: 1.0
      miss_rate: 0.08
      spurious_rate: 0.15
      spurious_size_px: 6.0
      score_mean: 0.8
      min_area_px: 4
  models:
    weights_dir: models
    device: cpu
    box_threshold: 0.3
    text_threshold: 0.25
    max_detections: 12
  learned:                   # the vision stage's networks: the same folder as vision.dir of the profile
    models_dir: data/vision/default
    batch: 8
  flow:
    method: dis
    preset: medium
    fb_threshold_px: 1.0
  tracker:
    min_iou: 0.3
    min_score: 0.35
    max_missed: 3
    min_length: 3
    gate_fraction: 0.15
  report_frames: 4

depth:
  gaps:  # frame pairs (i, i+g), i a multiple of g (Luo et al. 2020)
  - 1
  - 2
  - 4
  - 8
  points_per_pair: 500       # static flow correspondences sampled per pair and iteration
  pool_per_pair: 20000       # correspondences kept per pair to sample from
  iterations: 120
  lr: 0.02                   # Adam: depth correction
  pose_lr: 0.0005            # Adam: camera pose twists (rad, m)
  field_cells: 2             # the correction's smooth field: bilinear over 3x3 knots per frame
  w_reprojection: 1.0
  w_disparity: 1.0
  w_anchor: 10.0
  w_field: 0.01
  fb_threshold_px: 1.0
  dynamic_labels:
  - hand
  moving_px: 0.5              # px: median flow residual of a track under the camera motion that makes it moving
  ransac_px: 1.0
  refine_poses: false        # keyframe PnP poses kept fixed, as Luo et al. keep their SfM poses (true: refined jointly)
  network_iterations: 40     # models backend: steps fine-tuning the depth network itself
  network_lr: 1.0e-5
  pairs_per_step: 2
  seed: 0
  report_frames: 4

ground:
  # learning to simulate (Eq. 1): a coarse twin of each PSAG, Adam on the actuated nodes' twists per subtask
  sources:  # PSAGs grounded (graph_gt: the upper bound of ground-truth perception, into data/ground_gt/)
  - graph
  res: 24                    # grid cells along the longest side of the material's box
  particles: 2000            # material points over all deformable nodes
  margin_m: 0.02
  cfl: 0.45
  dt_max: 0.004              # s; mostly the CFL limit (cfl) sets the step at the default twin
  mass_scale: 16.0           # solids: density x16, gravity /16 (weights and stresses kept, dt x4); off with fluid
  fluid_sound_speed: 5.0     # m/s, a fluid's numerical bulk modulus lowered to it
  damping: 0.0
  min_tool_cells: 2.0
  action_dt: 0.2             # s: one twist per actuated node per action step (5 Hz)
  smooth_frames: 2.0
  moving_m: 0.01
  lambda1: 1.0               # contact KL + separation of a cut
  lambda2: 1.0               # pose distance to the reference (receptacle frame)
  lambda3: 0.05              # work of the actions (1/J)
  contact_tau_cells: 0.5
  contact_sigma_m: 0.008
  separation_gap_cells: 1.0
  rotation_length_m: 0.05
  physical_forces: true      # the wrench (edges, wrench.parquet) from one more rollout without mass scaling
  iterations: 4              # Adam steps per subtask with contact ...
  plateau: 0.01              # ... ended at an iterate that lowers the best loss by less than this fraction (0: never)
  lr: 0.01
  segment: 64                # substeps between the backward's checkpoints; on CUDA rounded to whole action steps (psag.ground.optimize.checkpoint_segment: one CUDA graph, reports/bench/mpm.md)
  seed: 0
  device: cpu
  evaluate: true

transfer:
  # the ten novel-object test scenes (psag/corpus/scenes/test/), each paired with its task's demonstration video
  scenes:
  - cutting_avocado_firm
  - cutting_avocado_large
  - cutting_vegetable_banana
  - cutting_vegetable_tomato
  - pouring_liquid_tall_cup
  - pouring_liquid_viscous
  - rolling_dough_large
  - rolling_dough_stiff
  - slicing_pizza_flatbread
  - slicing_pizza_large
  videos:
    cutting_avocado: cutting_avocado
    cutting_vegetable: cutting_vegetable
    pouring_liquid: pouring_liquid
    rolling_dough: rolling_dough
    slicing_pizza: slicing_pizza
  psag_source: graph         # graph: data/graph (no forces) until ground's data/ground; graph_gt: upper bound
  seed: 0
  # the robot cell: eight RGB-D cameras on a ring (D435-like depth noise and holes), an AprilTag 36h11 board
  cell:
    cameras: 8
    width: 640
    height: 480
    hfov_deg: 69.0
    ring_radius_m: 0.55
    ring_height_m: 0.5
    jitter_m: 0.02
    jitter_deg: 2.0
    scene_origin:
    - 0.5
    - 0.0
    - 0.0
    board_pos:
    - 0.0
    - -0.25
    board:
      cols: 5
      rows: 3
      tag_m: 0.05
      gap_m: 0.01
  segment:
    voxel_m: 0.003
    table_clearance_m: 0.007
    cluster_eps_m: 0.012
    min_object_points: 60
  min_tags: 4
  key_stride: 1              # every PSAG frame is a pose-IK key pose; differential IK between at robot.control_dt
  reoptimise: false          # Eq. 1 again on the transferred PSAG (psag.ground, settings in transfer.ground)
  robot:
    control_dt: 0.002
    ik_restarts: 12
    ik_min_distance: 0.01

execute:
  # every method's program on trials of the test scenes: Drake dual-arm station + the scene's own MPM world
  scenes:
  - cutting_avocado_firm
  - cutting_avocado_large
  - cutting_vegetable_banana
  - cutting_vegetable_tomato
  - pouring_liquid_tall_cup
  - pouring_liquid_viscous
  - rolling_dough_large
  - rolling_dough_stiff
  - slicing_pizza_flatbread
  - slicing_pizza_large
  trials_per_scene: 2        # seeds per scene (2 scenes a task: 4 trials per task and method)
  seed: 0
  variation:                 # what a real cell varies between trials, drawn per trial seed
    shift_m: 0.02            # |dx|, |dy| of the objects on the table
    yaw_deg: 20.0            # about the object's vertical axis
    E:                       # factor on Young's modulus (a fluid: its viscosity)
    - 0.7
    - 1.4
    yield_stress:            # factor on the yield stress
    - 0.7
    - 1.4
  methods:
  - psag
  - psag_no_contact
  - psag_no_ref
  - psag_no_force
  - yodo
  - tf
  - irl
  - iw
  methods_params: {}         # method -> its own parameters (MethodContext.params), psag.execute.methods
  psag_source: ground        # the demonstration's grounded PSAG: data/ground/<video>
  k2: 0.003                  # Eq. 2 gain along the contact normal [m/N] where a method names none
  force_limit: 60.0          # |f| on the tool that stops the arm [N]
  settle_s: 0.3              # the rollout runs on this long after the program
  contact_distance_m: 0.004  # observables: tool within this of the material = in contact
  sim:
    res: 32                  # MPM grid cells along the trial world's longest side
    particles: 6000
    dt: 0.0005
    margin_m: 0.03
    res_by_task: {}          # task -> its own grid (a finer one for thin walls)
    device: cpu
  meshcat: true              # meshcat.html per trial and method (DVC-tracked, never git)
evaluate:
  # the paper's success criteria (Sec. IV-A) as bounds, judged on each trial's final state and observables
  bounds:
    link_factor: 1.8         # particles closer than this many lattice spacings belong to one piece (corpus.gt.link_cells)
    crumb_fraction: 0.04     # a part with less of the body's particles is a crumb (corpus.gt.piece_min_fraction)
    cavity_margin: 0.5       # lattice spacings outside a cavity's surface that still count as inside it
    cutting_avocado:
      pieces: 2
      min_obstacle_distance_m: 0.0   # the knife never enters the pit
    cutting_vegetable:
      pieces: 2
      max_cut_rms_spacings: 1.0      # cut surface's RMS off its best-fit plane (the lattice alone: ~0.3)
      max_board_force_N: 20.0        # peak tool-board force (the demonstrations peak at ~3 N)
    pouring_liquid:
      min_in: 0.95
      max_outside: 0.05
    rolling_dough:
      min_contact: 0.9               # share of the plan's contact steps with the tool on the dough
      min_reduction: 0.3
      pieces: 1
    slicing_pizza:
      pieces: 2
      max_crumbs: 0.04
      max_tool_force_N: 20.0         # peak force on the slicer (the demonstration peaks at ~1 N)
  z: 1.959964                # normal quantile of the 95 % Wilson intervals
report:
  # reports/index.html: one static page over whatever the stages wrote (pictures beside it under reports/)
  title: PSAG report
  stages:  # whose metrics, pictures and parameter version the page shows, in this order
  - corpus
  - shapes
  - vision
  - perceive
  - depth
  - graph
  - ground
  - transfer
  - execute
  - evaluate
  browser_check: true        # open the page in headless Chromium: no console error, every image loads; screenshot
  chromium: /usr/bin/chromium
  screenshot_width: 1280

profiles:
  ci:
    perceive:
      report_frames: 3
      learned:
        models_dir: data/vision/ci
    depth:
      gaps:
      - 1
      - 2
      - 4
      points_per_pair: 400
      iterations: 60
      report_frames: 3
    corpus:
      videos:
        cutting_avocado:
          seconds: 1.5
        cutting_vegetable:
          seconds: 1.5
        pouring_liquid:
          seconds: 2.0
        rolling_dough:
          seconds: 1.5
        slicing_pizza:
          seconds: 1.5
      render:  # at 96x72 a knife or hand is a few dozen points
        width: 160
        height: 120
        fps: 10.0
        contact_sheet_frames: 3
      sim:
        res: 32
        particles: 2500
        dt: 0.001
      gt:
        surface_samples: 600
    graph:
      contact_threshold_m: 0.006
      contact_threshold_px: 5.0  # cleaning drops 2 px each side of a depth edge (psag.graph.clean): touching clouds lie up to 4 px + a voxel apart (ci px ~3 mm)
      motion_threshold_m: 0.01  # the sampling jitter of still objects reaches ~6 mm
      motion_noise_factor: 3.5  # 15 frames, not 60: a still object's max-over-frames motion stays nearer its jitter
      voxel_m: 0.004
    shapes:
      library:
        per_category: 3
        surface_points: 512
      encoder:
        epochs: 6
        views_per_shape: 3
      dir: data/shapes/ci
    vision:
      dir: data/vision/ci
      dataset:
        scenes: 40
        val_scenes: 6
        views: 2
        width: 80
        height: 60
      nets:
        depth_channels:
        - 8
        - 16
        - 32
        - 48
        seg_channels:
        - 8
        - 16
        - 32
        - 48
      train:
        epochs: 4
    ground:
      res: 16
      particles: 600
      iterations: 2
      action_dt: 0.25
    transfer:
      scenes:
      - slicing_pizza_flatbread
      - cutting_vegetable_tomato
      psag_source: graph_gt    # ci video (96x72) is too coarse for the perceived graph to find the tool
      cell:
        width: 424
        height: 240
      key_stride: 2
      robot:
        # the default's 12: restarts cost only where a key pose fails (a solve ~0.05 s), and 4 random seeds
        # left the ci YODO pouring trial's key pose 4 (carton 0.67 m out) 0.3 mm / 1.1 deg short, 12 reach it
        ik_restarts: 12
      reoptimise: true         # Eq. 1 again in the cell (psag.ground at its ci size): ~1 min a scene here
      ground:
        res: 16
        particles: 600
        iterations: 2
        action_dt: 0.25
    execute:
      scenes:                # the first test scene of each task, one trial each
      - cutting_avocado_firm
      - cutting_vegetable_banana
      - pouring_liquid_tall_cup
      - rolling_dough_large
      - slicing_pizza_flatbread
      trials_per_scene: 1
      methods:
      - psag
      - yodo
      sim:
        # every task at the corpus's ci grid (32; the trial world's box is 0.2-0.3 m, a cell 6-9 mm). At 16:
        # the cup's walls (1.6 cells) close; a blade, thickened to 2 cells (psag.execute.world.thickened_tools),
        # is 4.6 cm thick, wider than the banana, and a scripted plunge through it to the board leaves one
        # piece (tests/execute/test_cut_world.py); the dough is 2 cells tall and a scripted roll that flattens
        # it by 45 % at 32 flattens it by 3 % (tests/execute/test_roll_world.py). Cost: the 1 s plunge's rollout
        # 7.2 s at 16, 9.4 s at 32 (load 3.9); a whole ci trial (perception, Eq. 1 in the cell, PSAG and YODO)
        # 26 s / 18 s (vegetable / dough at 16) against 95 s / 68 s at 32 (load 4-5)
        res: 32
        res_by_task: {}
        particles: 1500
      meshcat: false
    evaluate: {}
  default:
    perceive: {}
    depth: {}
    corpus: {}
    graph: {}
    shapes: {}
    vision: {}
    ground: {}
    transfer: {}
    execute: {}
    evaluate: {}
    report: {}
  paper:
    perceive:
      learned:
        models_dir: data/vision/paper
    depth:
      gaps:
      - 1
      - 2
      - 4
      - 8
      - 16
      - 32
      points_per_pair: 4000
      iterations: 1000
    corpus: {}
    graph: {}
    shapes:
      library:
        per_category: 32
      encoder:
        epochs: 120
        views_per_shape: 12
      dir: data/shapes/paper
    vision:
      dir: data/vision/paper
      dataset:
        scenes: 600
        val_scenes: 60
      train:
        epochs: 8
    ground:
      res: 48
      particles: 20000
      mass_scale: 1.0
      action_dt: 0.1
      iterations: 30
    transfer:
      cell:
        width: 1280
        height: 720
      robot:
        ik_restarts: 24
    execute:
      trials_per_scene: 10   # 20 trials per task and method
      sim:
        res: 48
        particles: 20000
    evaluate: {}
