# The `large` preset, issue #12's recipe: `blink run --params presets/large.yaml` (resumable; see docs/results.md
# for its measured accuracy and run time). 5 000 uniform samples, 95 000 chosen by uncertainty sampling (rule
# active: the samples of docs/results.md's "al" rows), the step model on all 100 000, evaluated on 20 000 fresh
# uniform test steps. `refine.rule: tree2010` with seed 1 gives the earlier recipe (the "tree" rows).
# Only the differences from params.yaml: the loader deep-merges these sections onto the base file.
base: ../params.yaml

sample:
  budget: 5000

refine:
  budget: 95000            # new f evaluations chosen by the sampler
  rule: active             # uncertainty sampling (pipeline.sampling.active)
  seed: 4242               # the seed of docs/results.md's run

model:
  test_budget: 20000       # fresh uniform test steps with their true f
  test_seed: 990003        # a test set never looked at before release 0.5.0 (0.4.0 was tested on 990001)
  curve_points: 5
