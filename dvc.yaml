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
