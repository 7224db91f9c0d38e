# PSAG parameters: one section per stage, loaded into a frozen typed config (psag/config.py).
# `profile` picks an entry of `profiles`, deep-merged over the sections; the `profile` argument
# of load_config or the environment variable PSAG_PROFILE overrides this choice.
profile: default

corpus: {}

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
    corpus: {}
  default:
    corpus: {}
  paper:
    corpus: {}
