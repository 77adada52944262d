# The `yaw` preset, issue #15's recipe: turning steps x = (x_s, y_s, theta_s, x_e, y_e, theta_e) (m, rad),
# `blink run --params presets/yaw.yaml` (resumable; run it in a folder or clone of its own: it writes the same
# data/ and reports/ paths as the 4-D presets). 10 000 uniform samples of the 6-D step box, 290 000 chosen by
# uncertainty sampling, the step model (its turning features) on all 300 000, evaluated on 20 000 fresh uniform
# test steps. The yaws span [-0.4, 0.4] rad (23 deg): the per-step turn of footstep planners, and inside the hip
# yaw joint's reach (the waist turns by half the swing sole's yaw; Talos's hip yaw limit 0.349 rad inwards allows
# toe-in to about -0.7 rad). Only the differences from params.yaml: the loader deep-merges these sections.
base: ../params.yaml

sample:
  budget: 10000
  lower: [-0.45, -0.05, -0.4, -0.45, -0.05, -0.4]   # x_s, y_s, theta_s, x_e, y_e, theta_e
  upper: [0.45, 0.55, 0.4, 0.45, 0.55, 0.4]

refine:
  budget: 290000           # new f evaluations chosen by the sampler (300 000 in all: #15's budget)
  rule: active             # uncertainty sampling (pipeline.sampling.active)
  seed: 4243

model:
  name: talos_step_yaw
  test_budget: 20000       # fresh uniform 6-D test steps with their true f
  test_seed: 990102        # never looked at before release 0.5.0 (0.4.0 was tested on 990101)
  conservative_precision: 0.995    # the second operating point in 6-D: 99.9 % held-out cost 13 points of recall
  conservative_lower_bound: 0.99   # in 0.4.0 (87.1 %); this one sits between it and the default
  curve_points: 3
  baseline_max: 50000      # the evaluate stage's SVC sanity baseline (the field comparison: bench_models.py)
