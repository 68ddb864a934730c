# An example grid for `python -m experiments.sweep --grid experiments/configs/sweep.yaml`:
# one plant and one controller parameter, every method × grid point × seed. Keys of
# `grid` are dotted config keys; the other top-level sections override code defaults.
sweep:
  methods: [fuzzy-wavelet, pi]
  seeds: 2
  grid:
    plant.flexspline_stiffness: [150.0, 300.0, 600.0]
    adaptive.k: [0.02, 0.03, 0.05]
sim:
  duration: 30.0
