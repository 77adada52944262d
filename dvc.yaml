# One stage = one `blink` command = one module of stages/. Run with `dvc repro` (pip install dvc). Stages that keep
# resumable outputs get --replace-stale: an output of other params is renamed <name>.stale.<k> instead of refused
# (DVC has it in its cache), so `dvc exp run -S sample.seed=1` works.
# Code deps: the subpackages and the shared modules (pipeline/__init__, angles, fileio, params, plots, progress,
# signals, storage, timing, validation) each stage imports, and the stage modules; tests/test_dvc_deps.py checks
# that they cover every pipeline/ and stages/ file each stage imports (so editing pipeline/mpc reruns the MPC stages
# only).
stages:
  gait:
    cmd: python -m stages.gait_demo
    deps:
      - pipeline/robot
      - pipeline/gait
      - pipeline/oracle
      - pipeline/viewer
      - pipeline/__init__.py
      - pipeline/angles.py
      - pipeline/fileio.py
      - pipeline/params.py
      - pipeline/plots.py
      - pipeline/progress.py
      - pipeline/signals.py
      - pipeline/storage.py
      - pipeline/timing.py
      - pipeline/validation.py
      - stages/__init__.py
      - stages/walking.py
      - stages/gait_demo.py
    params:
      - robot
      - gait
      - demo
      - oracle
    outs:
      - data/gait/default_step.h5
      - reports/gait/default_step.html
      - reports/gait/summary.json:
          cache: false
    plots:
      - reports/gait/default_step.png:
          cache: false

  f_slice:
    cmd: python -m stages.f_slice
    deps:
      - pipeline/robot
      - pipeline/gait
      - pipeline/oracle
      - pipeline/__init__.py
      - pipeline/angles.py
      - pipeline/fileio.py
      - pipeline/params.py
      - pipeline/plots.py
      - pipeline/progress.py
      - pipeline/signals.py
      - pipeline/storage.py
      - pipeline/timing.py
      - pipeline/validation.py
      - stages/__init__.py
      - stages/walking.py
      - stages/f_slice.py
    params:
      - robot
      - gait
      - oracle
      - slice
      - sample.jobs
    outs:
      - data/f_slice.h5
    plots:
      - reports/f_slice.png:
          cache: false

  yaw_slice:
    cmd: python -m stages.yaw_slice
    deps:
      - pipeline/robot
      - pipeline/gait
      - pipeline/oracle
      - pipeline/__init__.py
      - pipeline/angles.py
      - pipeline/fileio.py
      - pipeline/params.py
      - pipeline/plots.py
      - pipeline/progress.py
      - pipeline/signals.py
      - pipeline/storage.py
      - pipeline/timing.py
      - pipeline/validation.py
      - stages/__init__.py
      - stages/walking.py
      - stages/f_slice.py
      - stages/yaw_slice.py
    params:
      - robot
      - gait
      - oracle
      - slice
      - sample.jobs
    outs:
      - data/yaw_slice.h5
    plots:
      - reports/yaw_slice.png:
          cache: false

  sample:
    # persist: an interrupted run resumes from data/samples.h5.journal; a larger budget extends the file; another
    # seed or box sets it aside as data/samples.h5.stale.<k> (--replace-stale) and starts over.
    cmd: python -m stages.sample --replace-stale
    deps:
      - pipeline/robot
      - pipeline/gait
      - pipeline/oracle
      - pipeline/sampling
      - pipeline/__init__.py
      - pipeline/angles.py
      - pipeline/fileio.py
      - pipeline/params.py
      - pipeline/plots.py
      - pipeline/progress.py
      - pipeline/signals.py
      - pipeline/storage.py
      - pipeline/timing.py
      - pipeline/validation.py
      - stages/__init__.py
      - stages/walking.py
      - stages/sample.py
    params:
      - robot
      - gait
      - oracle
      - sample
    outs:
      - data/samples.h5:
          persist: true

  refine:
    # persist: an interrupted run resumes from data/tree.h5.journal (rounds replayed bit for bit).
    cmd: python -m stages.refine --replace-stale
    deps:
      - pipeline/robot
      - pipeline/gait
      - pipeline/oracle
      - pipeline/sampling
      - pipeline/__init__.py
      - pipeline/angles.py
      - pipeline/fileio.py
      - pipeline/params.py
      - pipeline/plots.py
      - pipeline/progress.py
      - pipeline/signals.py
      - pipeline/storage.py
      - pipeline/timing.py
      - pipeline/validation.py
      - stages/__init__.py
      - stages/walking.py
      - stages/refine.py
      - data/samples.h5
    params:
      - robot
      - gait
      - oracle
      - refine
      - sample.jobs
      - slice.start
    outs:
      - data/tree.h5:
          persist: true
    plots:
      - reports/tree_slice.png:
          cache: false

  tree_demo:
    cmd: python -m stages.tree_demo
    deps:
      - pipeline/sampling
      - pipeline/__init__.py
      - pipeline/fileio.py
      - pipeline/params.py
      - pipeline/plots.py
      - pipeline/progress.py
      - pipeline/signals.py
      - pipeline/storage.py
      - pipeline/validation.py
      - stages/__init__.py
      - stages/tree_demo.py
    params:
      - refine.rho_boost
      - refine.batch
      - refine.seed
    plots:
      - reports/tree_analytic.png:
          cache: false

  fit:
    cmd: python -m stages.fit
    deps:
      - pipeline/sampling
      - pipeline/model
      - pipeline/__init__.py
      - pipeline/fileio.py
      - pipeline/params.py
      - pipeline/plots.py
      - pipeline/progress.py
      - pipeline/signals.py
      - pipeline/storage.py
      - pipeline/validation.py
      - stages/__init__.py
      - stages/fit.py
      - data/tree.h5
    params:
      - model.kind
      - model.hip_offset
      - model.learning_rate
      - model.max_leaf_nodes
      - model.max_depth
      - model.gate_probes
      - model.gate_exact_volume
      - model.gate_max_leaves
      - model.variant
      - model.clip
      - model.ridge
      - model.min_samples
      - model.holdout
      - model.selection_beta
      - model.threshold
      - model.conservative_precision
      - model.conservative_lower_bound
      - model.seed
    outs:
      - data/fit
      - reports/fit.json:
          cache: false

  export:
    cmd: python -m stages.export
    deps:
      - pipeline/robot
      - pipeline/sampling
      - pipeline/model
      - pipeline/__init__.py
      - pipeline/fileio.py
      - pipeline/params.py
      - pipeline/plots.py
      - pipeline/progress.py
      - pipeline/signals.py
      - pipeline/storage.py
      - pipeline/validation.py
      - stages/__init__.py
      - stages/fit.py
      - stages/export.py
      - data/fit
    params:
      - robot
      - model.name
      - model.kind
      - model.threshold
    outs:
      - models/talos_step.npz

  evaluate:
    cmd: python -m stages.evaluate --replace-stale
    deps:
      - pipeline/robot
      - pipeline/gait
      - pipeline/oracle
      - pipeline/sampling
      - pipeline/model
      - pipeline/viewer
      - pipeline/__init__.py
      - pipeline/angles.py
      - pipeline/fileio.py
      - pipeline/params.py
      - pipeline/plots.py
      - pipeline/progress.py
      - pipeline/signals.py
      - pipeline/storage.py
      - pipeline/timing.py
      - pipeline/validation.py
      - stages/__init__.py
      - stages/walking.py
      - stages/fit.py
      - stages/export.py
      - stages/evaluate.py
      - models/talos_step.npz
      - data/samples.h5
    params:
      - robot
      - model.test_budget
      - model.test_seed
      - model.curve_points
    outs:
      - data/test_samples.h5:
          persist: true
      - data/baseline_samples.h5:
          persist: true
      - reports/metrics.json:
          cache: false
      - reports/learning_curve.json:
          cache: false
      - reports/model.html
    metrics:
      - reports/model_summary.json:
          cache: false
    plots:
      - reports/precision_recall.png:
          cache: false

  publish:
    # Under DVC the release folder of [model].version is this stage's output: DVC removes it before the stage
    # runs and caches every revision's copy (`dvc push` sends it to the remote, `dvc checkout` brings an older one
    # back). Outside DVC (`blink publish`) a version is released once and never overwritten.
    cmd: python -m stages.publish
    deps:
      - pipeline/robot
      - pipeline/gait
      - pipeline/oracle
      - pipeline/sampling
      - pipeline/model
      - pipeline/viewer
      - pipeline/__init__.py
      - pipeline/angles.py
      - pipeline/fileio.py
      - pipeline/params.py
      - pipeline/plots.py
      - pipeline/progress.py
      - pipeline/signals.py
      - pipeline/storage.py
      - pipeline/timing.py
      - pipeline/validation.py
      - stages/__init__.py
      - stages/walking.py
      - stages/fit.py
      - stages/export.py
      - stages/evaluate.py
      - stages/publish.py
      - models/talos_step.npz
      - reports/metrics.json
    params:
      - robot
      - model.name
      - model.version
      - model.dvc_remote
    outs:
      - models/registry/${model.name}/${model.version}

  record_walks:
    cmd: python -m stages.record_walks
    deps:
      - pipeline/mpc
      - pipeline/__init__.py
      - pipeline/angles.py
      - pipeline/fileio.py
      - pipeline/params.py
      - pipeline/plots.py
      - pipeline/progress.py
      - pipeline/signals.py
      - pipeline/storage.py
      - pipeline/validation.py
      - stages/__init__.py
      - stages/record_walks.py
    params:
      - mpc
    outs:
      - data/walks

  bench_mpc:
    cmd: python -m stages.bench_mpc
    deps:
      - pipeline/mpc
      - pipeline/__init__.py
      - pipeline/angles.py
      - pipeline/fileio.py
      - pipeline/params.py
      - pipeline/plots.py
      - pipeline/progress.py
      - pipeline/signals.py
      - pipeline/storage.py
      - pipeline/validation.py
      - stages/__init__.py
      - stages/record_walks.py
      - stages/bench_mpc.py
      - data/walks
    params:
      - mpc.bench_repeats
      - mpc.drift_iterations
    outs:
      # summary.json, summary.md, fig5_time_per_qp_<walk>.png, fig6_active_<walk>.png, fig6_closed_loop_<walk>.png
      - reports/mpc:
          cache: false

plots:
  - learning_curve:
      template: linear
      x: samples
      y:
        reports/learning_curve.json: [model_precision, model_recall, svc_precision, svc_recall]
      title: precision and recall on the fresh test steps against the number of training samples
      y_label: share of the test steps
