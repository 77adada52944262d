# The `full` preset: `blink run --params presets/full.yaml` (7.4 min on 2 cores; results in docs/results.md).
# Only the differences from params.yaml: the loader deep-merges these sections onto the base file.
base: ../params.yaml

sample:
  budget: 10000

refine:
  budget: 10000            # new f evaluations chosen by the tree

model:
  test_budget: 2000        # fresh uniform test steps with their true f
  curve_points: 5
