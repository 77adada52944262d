# Parameters of every stage (read by stages/*.py, the blink CLI and dvc repro). SI units.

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
