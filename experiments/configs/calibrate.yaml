# Search space of `python -m experiments.calibrate` and `python -m experiments.sensitivity`.
# Only constants the thesis leaves open, each shared by every method of the table (never one
# per method); each range is argued in docs/MODEL.md ("Calibration: the search space").
# Plant v4 (issue 30, item 8): FA2's τ and C^m, RBF's one σ and the plant's unmeasured
# magnitudes, at most 8, fitted on 4 members of the friction family × 2 seeds and validated
# on 4 other members. Counted against the numbers fitted in docs/MODEL.md.
# A range outside a field's own bounds, an a-priori value (hdsim's default) outside its
# range or an unknown key stops the program with one line, exit code 2.
space:
  fuzzy.weight_filter_tau: {low: 0.02, high: 2.0, log: true}     # τ of C_i* (eq 50), s
  fuzzy.weight_threshold: {low: 0.001, high: 0.1, log: true}     # C^m (eq 50), V
  network.rbf_sigma: {low: 0.01, high: 0.2, log: true}           # σ of every RBF node (eq 14), rev
  plant.flexspline_damping: {low: 0.5, high: 5.0, log: true}     # d_s, N·m·s/rad (unmeasured)
  plant.kinematic_error_wave: {low: 0.0, high: 4.36e-4}          # A_2, rad at the output (≤ RSF-5B's 3 arc-min p-p)
  friction.output_modulation: {low: 0.0, high: 0.3}              # m, friction × (1 + m sin(q_m/N)) (item 5, D1–D7)
  friction.warmup_drop: {low: 0.0, high: 0.3}                    # d, friction × (1 − d(1 − e^{−t/120 s}))
  friction.ripple_speed_gain: {low: 0.0, high: 0.6}              # a, ripple × (1 + a tanh(q̇/v_c)), direction

study:
  members: [0, 1, 2, 3]       # friction family members fitted on (friction.profile.seed)
  seeds: 2                    # each member on run seeds 0–1 at full fidelity
  duration: 120.0             # s, the thesis's run length
  low_fidelity: [[20.0, 1], [60.0, 1]]    # (s, seeds of every member): every trial starts at the first
  reduction_factor: 3         # a rung promotes the best third
  startup_trials: 10
  sampler_seed: 0

objective:
  node_weight: 1.0
  inversion_penalty: 0.5
  diverged_penalty: 5.0
  target_penalty: 1.0         # per target of the compare's verdict missed (issue 30's, A_d's among them)

validation:
  seeds: []                   # no held-out seeds on the fit's members: the members are the test
  members: [4, 5, 6, 7]       # held out: never run in the fit
  member_seeds: [0, 1]
  profiles: []                # the random family of plant v3 is not the friction family's
