# Parameters of every stage (read by stages/*.py, the blink CLI and dvc repro). SI units.

# The robot every stage walks: a shipped description (pipeline/robot/descriptions/: talos, romeo, g1) or the path of
# a description file (robots/<name>.yaml; fields in pipeline/robot/description.py).
robot:
  name: talos

# Gait generator (pipeline.params.GaitParams; defaults from the HRP-2 experiments of this line of work).
gait:
  control_period: 0.005    # s
  preview_horizon: 1.6     # s
  initial_rest: 1.2        # s, at rest before the first ZMP transfer
  double_support: 0.1      # s, each ZMP transfer
  single_support: 0.78     # s
  final_rest: 1.2          # s, the CoM comes to rest
  swing_height: 0.07       # m
  preview_q: 1.0
  preview_r: 1.0e-6
  com_height: null         # null: the robot's reference-posture CoM height (Talos: 0.8767 m)
  com_tracking: com        # com | waist
  ik_tolerance: 1.0e-6     # m
  ik_max_iterations: 20

# The step walked by the main job (blink run / dvc stage gait): left sole from (xs, ys) to (xe, ye), m.
demo:
  step: [0.0, 0.17, 0.2, 0.17]

# Feasibility oracle f (pipeline.params.OracleParams): term t = (worst margin - safety) / scale, f = min t.
oracle:
  joint_position_safety: 0.0524    # rad (3 deg)
  joint_position_scale: 0.1745     # rad (10 deg)
  joint_velocity_safety: 0.5       # rad/s
  joint_velocity_scale: 2.0        # rad/s
  collision_safety: 0.005          # m (convex hulls; Talos's thighs are 11 mm apart standing)
  collision_scale: 0.05            # m
  zmp_support_safety: 0.01         # m inside the support polygon
  zmp_support_scale: 0.05          # m
  zmp_max_deviation: 0.05          # m allowed between the multi-body ZMP and its reference
  zmp_max_deviation_scale: 0.05    # m
  zmp_rms_deviation: 0.02          # m allowed (root mean square)
  zmp_rms_deviation_scale: 0.02    # m
  reach_scale: 0.05                # m
  sole_x: null                     # m, sole contact patch in the sole frame; null: the robot's (Talos: [-0.108, 0.097])
  sole_y: null                     # m; null: the robot's (Talos: [-0.062, 0.062])
  collision_tolerance: 1.0e-5      # m

# Uniform sampling of the step box (blink sample / dvc stage sample).
sample:
  budget: 512
  seed: 0
  chunk_size: 32
  jobs: 2
  lower: null        # m: x_s, y_s, x_e, y_e; null: the robot's step box (Talos: [-0.45, -0.05, -0.45, -0.05])
  upper: null        # m; null: the robot's (Talos: [0.45, 0.55, 0.45, 0.55])
  out: data/samples.h5

# f over landing positions for a fixed swing start (stage f_slice, reports/f_slice.png).
slice:
  start: [0.0, 0.17]        # m, swing start (x_s, y_s)
  x_e: [-0.45, 0.45]        # m
  y_e: [-0.05, 0.55]        # m
  resolution: [37, 31]      # grid points along x_e, y_e
  landing_yaws: [-0.4, 0.0, 0.4]   # rad, turning slices (stage yaw_slice): one (x_e, y_e) grid per landing yaw
  yaw_landing_y: 0.2        # m, landing y_e of the turning slice over (x_e, theta_e)
  yaw_range: [-0.8, 0.8]    # rad, its theta_e range
  yaw_resolution: 33        # grid points along theta_e

# Adaptive refinement with the box tree (blink refine / dvc stage refine).
refine:
  budget: 512              # new f evaluations chosen by the tree
  rule: tree2010           # tree2010: the paper's box tree | straddle: Lipschitz straddle | active: uncertainty sampling
  rho_boost: 0.5           # probability of sampling the frontier boxes
  k_max: null              # split threshold; null: 2 d = 8
  batch: 16                # points per round, evaluated in parallel
  candidates: 40           # farthest-point sampling candidates
  fps_margin: 0.0          # FPS keeps away from samples in the leaf box grown by this many widths (0: own samples only)
  lookahead: false         # rule tree2010: propose each round while the previous one is evaluated (workers never wait)
  straddle_candidates: 100 # rule straddle: uniform candidates per new sample
  straddle_neighbours: 8   # rule straddle: nearest samples a candidate's score looks at
  straddle_clip: 0.1       # rule straddle: |f| clipped to this before it certifies a ball (feasible f <= 0.125)
  active_pool: 200000      # rule active: uniform candidates per round (boosted trees pick the least certain)
  active_growth: 0.1       # rule active: a round adds this share of the samples so far,
  active_min_batch: 1000   # rule active: and at least this many
  seed: 1
  samples: data/samples.h5
  out: data/tree.h5

# Leaf models, compact evaluator, honest evaluation, publishing (stages fit, export, evaluate, publish).
model:
  name: talos_step
  kind: steps              # steps: boosted trees on step features behind a box-tree gate | leaves: the paper's leaf models
  hip_offset: 0.085        # m, Talos's pelvis-to-hip-joint distance (features of kind steps)
  learning_rate: [0.1, 0.2, 0.3]  # kind steps: grid, 3-fold cross-validation on the samples (best F1)
  max_leaf_nodes: [31, 63]  # kind steps: leaves per boosted tree, grid
  max_depth: 8             # kind steps: levels per tree at most (null: no limit): an exact query's cost
  gate_probes: 256         # kind steps: classifier queries per gate box
  gate_exact_volume: 0.02  # kind steps: split the gate until its uncertain boxes cover at most this share of the box
  gate_max_leaves: 100000  # kind steps: ... or until it has this many leaves
  variant: auto            # kind leaves: lsq | svr | logit | auto (the best on held-out samples)
  clip: [1.0, 0.25, 0.1, 0.05]  # leaf targets clip(f, -clip, clip); a list: the best on held-out samples is kept
  ridge: 1.0e-3
  min_samples: [null, 60]  # per fitted leaf; null: 30 (twice the quadratic's coefficients); a list: a grid, as clip
  holdout: 0.2
  selection_beta: 0.5      # the grid's best held-out F_beta is kept: beta < 1 weighs precision more than recall
  threshold: 0.0           # feasible iff f_hat > threshold
  conservative_precision: 0.999     # second operating point: held-out precision at least this,
  conservative_lower_bound: 0.995   # with its one-sided 95 % Clopper-Pearson lower bound at least this
  seed: 0
  test_budget: 400         # fresh uniform test steps with their true f
  test_seed: 1000          # never used for training (must differ from sample.seed)
  curve_points: 4
  baseline_max: null       # the evaluate stage's SVC baseline trains on at most this many uniform samples (null: all)
  version: 0.5.0
  dvc_remote: null         # a DVC remote to push published models to

# Walking LMPC and the solver benchmark (stages record_walks, bench_mpc; pipeline.mpc).
mpc:
  lmpc:
    period: 0.02           # s
    horizon: 75            # samples (1.5 s)
    com_height: 0.814      # m (HRP-2 sized; Talos: 0.8767)
    jerk_weight: 1.0e-6
    velocity_weight: 1.0
    zmp_weight: 4.0        # ZMP centring / velocity = 4: ~10-20 active constraints of 150 at steady state
    foot_length: 0.2       # m
    foot_width: 0.1        # m
  duration: 10.0           # s per walk (500 QPs)
  bench_repeats: 3         # every QP timed this many times from the same solver state; best kept beside the first
  drift_iterations: [2, 3, 5]  # closed loop with PLDP (warm, no removal) at these iteration limits against the exact walk
  walks:                   # plan: straight | turning | lateral | start_stop; push: CoM velocity change (m/s) at time (s)
    - {name: straight, plan: straight}
    - {name: straight_push, plan: straight, push: {time: 5.0, velocity: [0.0, 0.15]}}
    - {name: turning, plan: turning}
    - {name: turning_push, plan: turning, push: {time: 4.0, velocity: [0.3, 0.0]}}
    - {name: lateral, plan: lateral}
    - {name: start_stop, plan: start_stop}
