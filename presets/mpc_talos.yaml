# LMPC with Talos's CoM height:
# `blink record-walks --params presets/mpc_talos.yaml && blink bench-mpc --params presets/mpc_talos.yaml`
# Only the differences from params.yaml: the loader deep-merges these sections onto the base file.
base: ../params.yaml

mpc:
  lmpc:
    com_height: 0.8767     # m: Talos's CoM height (the default params.yaml uses 0.814, HRP-2 sized)
