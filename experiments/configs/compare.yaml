# Defaults of `python -m experiments.compare`; written back into the output folder as
# config.yaml with every value the run used. Sections other than `compare` override
# hdsim's code defaults (see docs/MODEL.md); unknown keys stop the program.
compare:
  methods: [fuzzy-wavelet, fuzzy-fourier, pi, fuzzy-rbf, sanner-wavelet]
  seeds: 1
sim:
  duration: 120.0
  seed: 0
