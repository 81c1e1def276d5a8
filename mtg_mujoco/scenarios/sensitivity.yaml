# Sensitivity of the adaptive method to the choices the paper leaves open: the target
# floor eps, the RBF count and width, the forgetting time tau_f, the adaptation gain alpha and
# the number of cosine wave numbers K, one at a time around the defaults, on the default scenario
# (moving field, gamma = 0.2) with the paper's ideal integrators.
# Run: python -m mtg_mujoco.run scenarios/sensitivity.yaml (also part of mtg_mujoco.experiments).
study: sensitivity
base: moving.yaml
set:
  methods: [adaptive]
  dynamics.backend: ideal    # the paper's x_dot = u: the low-level effects are the tracking study
seeds: [0, 1, 2]
compare_ideal: false
axes:
  - {name: floor, key: target.floor, values: [0.0, 0.01, 0.05, 0.2]}       # eps [-]
  - {name: n_basis, key: model.n_basis, values: [6, 10, 14]}               # RBFs per axis
  - {name: width, key: model.width, values: [0.5, 1.0, 1.5]}               # sigma_b / spacing
  - {name: tau_f, key: model.tau_forget, values: [5.0, 10.0, 20.0, 40.0, .inf]}   # [s]
  - {name: alpha, key: model.alpha, values: [0.1, 1.0, 10.0]}              # adaptation gain
  - {name: K, key: ergodic.n_coeffs, values: [5, 10, 20]}                  # wave numbers per axis
