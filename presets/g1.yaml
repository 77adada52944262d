# The `g1` preset, issue #14: the footstep model of Unitree G1 (33.3 kg, legs 0.69 m hip to sole) with the large
# preset's recipe: `blink run --params presets/g1.yaml` (resumable; run it in a folder or clone of its own: it writes
# the same data/ and reports/ paths as the other presets). The robot's description
# (pipeline/robot/descriptions/g1.yaml) gives its legs (numeric IK), soles, foot boxes and the step box; this file
# gives the settings its physics needs. Only the differences from params.yaml.
base: ../params.yaml

robot:
  name: g1

gait:
  swing_height: 0.05       # m, as Romeo's (a leg of 0.69 m against Talos's 0.81 m)
  ik_tolerance: 1.0e-9     # m: G1's numeric legs track the CoM tick by tick; at 1e-6 each tick's leftover CoM error
                           # differs from its neighbours' and the finite-difference ZMP moves by up to 0.1 mm
                           # (f by 2.4e-3); at 1e-9 f is within 9.7e-7 of a 1e-11 m solve (docs/robots.md)

demo:
  step: [0.0, 0.18, 0.15, 0.18]   # m: feet 0.18 m apart (at its straight-leg 0.237 m, the ankle roll joints,
                                  # +-0.26 rad, leave 4 cm of their limit to shift the weight)

slice:
  start: [0.0, 0.18]
  x_e: [-0.384, 0.384]     # the step box's landing range
  y_e: [-0.043, 0.47]

sample:
  budget: 5000

refine:
  budget: 95000
  rule: active
  seed: 4245

model:
  name: g1_step
  hip_offset: 0.0645       # m, G1's hip pitch joints are 0.0645 m from the pelvis
  test_budget: 20000
  test_seed: 990302        # fresh uniform test steps, never looked at before the release (990301: the first fit's)
  conservative_precision: 0.972    # the second operating point: the held-out target whose threshold (0.465) met
  conservative_lower_bound: 0.962  # all three targets on seeds 990302 + 990303 (40 000 steps, g1_step 0.2.0:
                                   # precision 99.43 % [LB 99.03], NPV 99.920 %, recall 98.70 %; 0.995 / 0.99, the
                                   # releases before 0.3.0, gave NPV 99.82 %); tested on the fresh seed 990304
  curve_points: 5
  baseline_max: 5000       # the evaluate stage's SVC sanity baseline: the uniform samples (G1's uniform f costs 29 ms)
