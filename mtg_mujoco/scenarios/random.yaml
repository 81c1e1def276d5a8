# A seeded random field: six Gaussian bumps with random centres, widths and amplitudes. The
# field's seed is apart from the run's seed, so one field serves every run seed; the methods
# benchmark (`python -m mtg_mujoco.experiments methods`) draws fields 0..9 from it.
name: random
duration: 300.0
methods: [gaps, adaptive, uniform, lawnmower, voronoi]

field:
  kind: random
  seed: 0                  # the field's own seed, in [0, 2**63)
  count: 6                 # J bumps, 1..100
  sigmas: [1.5, 3.5]       # sigma of each bump uniform in [low, high] [m]
  scale: 1.0               # amplitudes uniform in [0.3, 1] x scale
  drift: 0.0               # distance each centre moves over T [m] (0: static), on the s-curve
  gamma: 0.2               # the s-curve exponent of a drifting field
