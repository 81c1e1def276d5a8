# Limited communication on the moving field (gamma = 0.2): each robot keeps its own model from
# the samples it has heard of, over a disk graph, one knob at a time around radius 5 m, every
# sample period, no delay, no drops; ideal integrators (the low-level effects are the tracking
# study's). radius 0 is each robot alone (model.sharing per_robot); 100 m (more than A's 28.3 m
# diagonal) is the pooled model. Coverage C_k is the team's (shared) except on the last axis,
# where each robot knows only what it has heard of (exchanged; docs/method.md, 3.1), and zeta
# adds the parameter consensus term (1/s; 0 is off).
# Run: python -m mtg_mujoco.run scenarios/comm.yaml
study: comm
base: moving.yaml
set:
  methods: [adaptive, gaps]
  dynamics.backend: ideal
  team.comm.kind: disk
  team.comm.radius: 5.0
seeds: [0, 1, 2, 3, 4]
compare_ideal: false
axes:
  - {name: radius, key: team.comm.radius, values: [0.0, 2.0, 5.0, 10.0, 100.0]}   # [m]
  - {name: delay, key: team.comm.delay, values: [0.0, 1.0, 5.0, 20.0]}            # [s]
  - {name: drop, key: team.comm.drop, values: [0.0, 0.2, 0.5, 0.8]}               # [-]
  - {name: period, key: team.comm.period, values: [0.5, 2.0, 10.0]}               # [s]
  - {name: coverage, key: team.comm.coverage, values: [shared, exchanged]}
  - {name: zeta, key: team.comm.zeta, values: [0.0, 1.0, 10.0]}                  # [1/s]
