# One stage = one `blink` command = one module of stages/. Run with `dvc repro` (pip install dvc).
stages:
  gait:
    cmd: python -m stages.gait_demo
    deps:
      - pipeline
      - stages/gait_demo.py
    params:
      - gait
      - demo
    outs:
      - data/gait/default_step.h5
    metrics:
      - reports/gait/summary.json:
          cache: false
    plots:
      - reports/gait/default_step.png:
          cache: false

  f_slice:
    cmd: python -m stages.f_slice
    deps:
      - pipeline
      - stages/f_slice.py
    params:
      - gait
      - oracle
      - slice
      - sample.jobs
    outs:
      - data/f_slice.h5
    plots:
      - reports/f_slice.png:
          cache: false

  sample:
    # persist: an interrupted run resumes from data/samples.h5.journal; changing [sample] seed/box on an existing
    # file is refused (remove data/samples.h5 to start over).
    cmd: python -m stages.sample
    deps:
      - pipeline
      - stages/sample.py
    params:
      - gait
      - oracle
      - sample
    outs:
      - data/samples.h5:
          persist: true

  refine:
    # persist: an interrupted run resumes from data/tree.h5.journal (rounds replayed bit for bit).
    cmd: python -m stages.refine
    deps:
      - pipeline
      - stages/refine.py
      - data/samples.h5
    params:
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
      - pipeline/tree.py
      - pipeline/analytic.py
      - stages/tree_demo.py
    params:
      - refine.rho_boost
      - refine.batch
      - refine.seed
    plots:
      - reports/tree_analytic.png:
          cache: false
