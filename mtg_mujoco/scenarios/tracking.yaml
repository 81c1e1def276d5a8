# Low-level tracking study: how far MuJoCo's velocity tracking departs from x_dot = u,
# and what it costs the coverage. The same task (static field, adaptive method, same seed) under
# one-at-a-time sweeps of the low-level settings; each setting is compared with its twin on the
# ideal integrator (same high-level settings). Run: python -m mtg_mujoco.run scenarios/tracking.yaml
# One setting as a normal run with videos: ... scenarios/tracking.yaml --setting tau=1
study: tracking
base: static.yaml            # the base scenario (defaults: tau = 0.05 s, control at 10 Hz)
set:                         # dotted overrides applied to every setting
  methods: [adaptive]
  # Contact is an axis of its own: with it on, robots that crowd the bumps push each other and
  # that swamps every other effect, so the other axes are measured without it; and without a
  # safety filter, whose corrections are not the low level's (safety.kind auto would put one
  # in front of a unicycle). The `defaults` and `office` bodies below are the bodies as a run
  # gets them: contacts on, the filter auto chooses, and on a walled domain.
  dynamics.contact: false
  safety.kind: none
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]   # each setting once per seed; the tables: mean ± std
mode: one_at_a_time          # each axis varied alone around the base | grid: every combination
compare_ideal: true          # ratios to the same setting on the ideal backend
axes:
  # servo time constant m / kv [s]: from 5 physics steps to 10 control periods
  - {name: tau, key: dynamics.tau, values: [0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0]}
  # actuator force bound per axis [N] (= acceleration bound for m = 1 kg); null = none
  - {name: force, key: dynamics.force_limit, values: [null, 20.0, 5.0, 2.0, 1.0, 0.5]}
  # actuation delay [s]: 0 to 3 control periods (MuJoCo's actuator delay)
  - {name: delay, key: dynamics.delay, values: [0.0, 0.05, 0.1, 0.2, 0.3]}
  # high-level control period [s]: 2, 4, 10, 20, 50 Hz (each divides the 0.5 s sample period)
  - {name: control_dt, key: rates.control_dt, values: [0.5, 0.25, 0.1, 0.05, 0.02]}
  # robot-robot contact
  - {name: contact, key: dynamics.contact, values: [false, true]}
  # the robot's body (models/README.md): the point mass; a differential-drive robot under
  # the projection map (l ahead of the axle: the method reads and steers that point) or
  # reading its axle's centre, or turning toward u then driving; a quadrotor at two attitude
  # bandwidths. Each against the ideal integrator x_dot = u.
  - name: body
    values:
      - {label: point, dynamics.robot: point}
      - {label: unicycle_l0.05, dynamics.robot: unicycle, dynamics.unicycle.projection: 0.05}
      - {label: unicycle_l0.1, dynamics.robot: unicycle, dynamics.unicycle.projection: 0.1}
      - {label: unicycle_l0.25, dynamics.robot: unicycle, dynamics.unicycle.projection: 0.25}
      - {label: unicycle_l0.1_centre, dynamics.robot: unicycle,
         dynamics.unicycle.projection: 0.1, dynamics.unicycle.reads: centre}
      - {label: unicycle_heading, dynamics.robot: unicycle, dynamics.unicycle.control: heading,
         dynamics.unicycle.reads: centre}
      - {label: quadrotor_w30, dynamics.robot: quadrotor,
         dynamics.quadrotor.attitude_bandwidth: 30.0}
      - {label: quadrotor_w10, dynamics.robot: quadrotor,
         dynamics.quadrotor.attitude_bandwidth: 10.0}
      - {label: unicycle_defaults, dynamics.robot: unicycle, dynamics.contact: true,
         safety.kind: auto}
      - {label: quadrotor_defaults, dynamics.robot: quadrotor, dynamics.contact: true,
         safety.kind: auto}
      - {label: point_office, dynamics.robot: point, dynamics.contact: true, safety.kind: auto,
         domain.kind: map, domain.file: office.png}
      - {label: unicycle_office, dynamics.robot: unicycle, dynamics.contact: true,
         safety.kind: auto, domain.kind: map, domain.file: office.png}
      - {label: quadrotor_office, dynamics.robot: quadrotor, dynamics.contact: true,
         safety.kind: auto, domain.kind: map, domain.file: office.png}
# Velocity trace (commanded vs actual) of one robot at a fast and a slow servo.
trace: {robot: 0, window: [100.0, 110.0], settings: [tau=0.01, tau=1]}
