# Sensitivity of the gaps method to its two knobs on the static field: beta (the weight of the
# model's uncertainty in the target, 0 = the paper's adaptive target) and delta (gaps.prior, the
# sampling time that halves the uncertainty at a point), every combination, ideal integrators.
# Run: python -m mtg_mujoco.run scenarios/gaps_static.yaml (docs/method.md reads it).
study: gaps_static
base: static.yaml
set:
  methods: [gaps]
  dynamics.backend: ideal
seeds: [0, 1, 2, 3, 4]
mode: grid
compare_ideal: false
axes:
  - {name: beta, key: gaps.beta, values: [0.0, 1.0, 2.0, 4.0, 8.0]}   # [-]
  - {name: prior, key: gaps.prior, values: [0.5, 1.0, 2.0]}          # delta [s]
