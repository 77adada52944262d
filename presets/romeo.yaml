# The `romeo` preset, issue #14: the footstep model of Romeo (40.5 kg, legs 0.68 m hip to sole against Talos's
# 0.81 m) with the large preset's recipe: `blink run --params presets/romeo.yaml` (resumable; run it in a folder or
# clone of its own: it writes the same data/ and reports/ paths as the other presets). The robot's description
# (pipeline/robot/descriptions/romeo.yaml) gives its legs, soles, collision pairs and the step box (around its
# feasible steps); this file gives the settings its physics needs. Only the differences from params.yaml.
base: ../params.yaml

robot:
  name: romeo

gait:
  swing_height: 0.05       # m: 7 cm asks Romeo's ankle pitch more than its -0.524 rad limit (0.07 x 0.68 / 0.81 = 0.059)

oracle:
  joint_velocity_safety: 0.1   # rad/s: Romeo's hip yaw joints are limited to 0.32 rad/s (Talos: 3.87), below 0.5

demo:
  step: [0.0, 0.192, 0.15, 0.192]   # m: feet 0.192 m apart (under the hips)

slice:
  start: [0.0, 0.192]
  x_e: [-0.3, 0.3]         # the step box's landing range (pipeline/robot/descriptions/romeo.yaml)
  y_e: [0.0, 0.4]
  resolution: [31, 21]     # 2 cm grid, as Talos's

sample:
  budget: 5000

refine:
  budget: 95000
  rule: active
  seed: 4244

model:
  name: romeo_step
  hip_offset: 0.096        # m, Romeo's hip centres are 0.096 m from the pelvis (Talos 0.085)
  test_budget: 50000        # 2 % of Romeo's box is feasible: 50 000 fresh steps hold about 1 000 feasible ones
  test_seed: 990202        # fresh uniform test steps, never looked at before the release (990201: the first fit's)
  conservative_precision: 0.995    # the second operating point, as the yaw model's: 99.9 % held-out gave 100.0 %
  conservative_lower_bound: 0.99   # precision and 94.96 % recall on seed 990201, the default 98.98 % and 99.35 %
  curve_points: 5
  baseline_max: 20000      # the evaluate stage's SVC sanity baseline
