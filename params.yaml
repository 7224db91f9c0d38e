# PSAG parameters: one section per stage, loaded into a frozen typed config (psag/config.py).
# `profile` picks an entry of `profiles`, deep-merged over the sections; the `profile` argument
# of load_config or the environment variable PSAG_PROFILE overrides this choice.
profile: default

corpus:
  # one entry per demonstration video: a scene spec (psag/corpus/scenes/<name>.yaml or a path),
  # the clip length and the seed of its geometry, appearance and camera wobble
  videos:
    cutting_avocado: {scene: cutting_avocado, seconds: 3.0, seed: 0}
    cutting_vegetable: {scene: cutting_vegetable, seconds: 3.0, seed: 0}
    pouring_liquid: {scene: pouring_liquid, seconds: 3.0, seed: 0}
    rolling_dough: {scene: rolling_dough, seconds: 3.0, seed: 0}
    slicing_pizza: {scene: slicing_pizza, seconds: 3.0, seed: 0}
  render: {width: 320, height: 240, fps: 20.0, hfov_deg: 58.0, shake_m: 0.004, shake_deg: 0.6,
           contact_sheet_frames: 4}
  sim: {res: 48, particles: 12000, dt: 0.0005, steps_per_frame: 1, device: cpu}  # dt: upper bound (CFL may lower it)
  gt: {contact_threshold_m: 0.004, link_cells: 1.8, piece_min_fraction: 0.04, surface_samples: 2000}

robot:
  plant_dt: 0.001          # Drake discrete step [s]
  control_dt: 0.002        # hybrid controller and Drake <-> MPM exchange period [s]
  mpm_dt_max: 0.0005       # MPM substeps per exchange = ceil(control_dt / min(this, CFL))
  k1: 1.0                  # equation 2: p_cmd = k1 p_sim + k2 (f_measured - f_sim)
  k2: [0.0, 0.0, 0.003]    # compliance per world axis [m/N]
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

profiles:
  ci:
    corpus:
      videos:
        cutting_avocado: {seconds: 1.5}
        cutting_vegetable: {seconds: 1.5}
        pouring_liquid: {seconds: 2.0}
        rolling_dough: {seconds: 1.5}
        slicing_pizza: {seconds: 1.5}
      render: {width: 96, height: 72, fps: 10.0, contact_sheet_frames: 3}
      sim: {res: 32, particles: 2500, dt: 0.001}
      gt: {surface_samples: 600}
  default:
    corpus: {}
  paper:
    corpus: {}
