# Moving field (paper Sec. IV-B, Fig. 5a): the two bumps cross the domain in opposite directions
# along y with the faster s-curve gamma = 0.3 (Fig. 5b), where the paper sees the adaptive method break down.
# Every key is optional; omitted keys take the defaults of docs/method.md. Units: metres, seconds.
name: moving_fast
duration: 300.0            # T [s], a whole number of control periods
seed: 0                    # seeds the random starts and the measurement noise, in [0, 2**63)
methods: [adaptive, uniform]   # adaptive: mu from the learned model; uniform: fixed mu = 1/|A|

domain:
  size: [20.0, 20.0]       # [Lx, Ly] [m]: A = [0, Lx] x [0, Ly]
  grid: 100                # G: cells per axis of the cell-centred grid (mu_k, metrics) [-], 2..1000

team:
  n_robots: 4              # N [-], 1..256; the MuJoCo team is built from models/robot.xml
  u_max: 1.0               # speed limit |u_i| (Euclidean norm) [m/s], (0, 100]
  initial_positions: null  # [[x, y], ...] [m], or null for seeded uniform random starts
  clearance: 0.03          # random starts keep this fraction of L from the symmetry lines [-]

rates:
  physics_dt: 0.002        # MuJoCo step h [s]
  control_dt: 0.1          # control period [s], a whole multiple of physics_dt; zero-order hold
  sample_rate: 2.0         # f_s: measurement + model update [Hz], at most 1 / control_dt

field:                     # phi(x, t) = sum_j A_j exp(-|x - c_j(t)|^2 / (2 sigma_j^2))
  bumps:
    - {center: [15.0, 0.0], end: [15.0, 20.0], sigma: 2.0, amplitude: 1.0}  # x = 0.75 L, up
    - {center: [8.0, 20.0], end: [8.0, 0.0], sigma: 2.2, amplitude: 1.0}    # x = 0.40 L, down
  # Path fraction p(s), s = t / T. scurve: p = s^g / (s^g + (1 - s)^g), speed gamma L / T at
  # mid-run, fast ends (the reading where "gamma closer to 1 is faster" holds).
  # speed: the same curve read as the speed profile, p = 2 int_0^s v_g.
  profile: scurve
  gamma: 0.3               # s-curve exponent in (0, 1]: 0.2 slow (Fig. 5a), 0.3 faster (Fig. 5b)
  noise_std: 0.0           # sigma_n of additive Gaussian measurement noise [phi units], 0..1000

model:                     # phi_hat = K(x)^T a_hat, Gaussian RBFs
  n_basis: 10              # n_b: centres per axis on linspace(0, L, n_b); m = n_b^2 [-], 2..30
  width: 1.0               # w_b: sigma_b = w_b * centre spacing [-], 0.01..100
  alpha: 1.0               # adaptation gain alpha in a_hat_dot = -alpha (Gamma a_hat - lambda)
  tau_forget: 20.0         # tau_f: forgetting time constant [s]; .inf = no forgetting
  sharing: pooled          # pooled: one model from all robots | per_robot: one model each
  integrator: exact        # exact (eigen-decomposition) | backward_euler

target:
  floor: 0.01              # eps in [0, 1): mu = max(phi_hat, eps max phi_hat) / integral

ergodic:
  n_coeffs: 10             # K: cosine wave numbers per axis, k in {0..K-1}^2 [-], 1..100
  s_k: paper               # paper: S_k = C_k - N t mu_k | integral: C_k - N int_0^t mu_k
  boundary: reflect        # reflect: a robot outside A turns its outward velocity inward | none

dynamics:                  # the low-level controller (method §6)
  backend: mujoco          # mujoco: velocity servos with mass and contacts | ideal: x_dot = u
  tau: 0.05                # servo time constant m / kv [s], 1e-4..100
  mass: 1.0                # robot mass [kg]
  radius: 0.25             # robot radius [m]
  force_limit: null        # actuator force bound per axis [N] (acceleration bound F/m), or null
  contact: true            # robot-robot contact
  wall_margin: 0.5         # the backstop beyond A [m] of every body and backend (never reached)

video:
  enabled: true            # write video_<method>.mp4 (or pass --no-video)
  width: 640               # [px], multiple of 16, <= 3840
  height: 480              # [px], multiple of 16, <= 2160
  fps: 15                  # video frame rate [1/s], <= 240; at most 100000 frames in all
  speed: 15.0              # simulated seconds per video second: 300 s -> 20 s of video
  shadows: false           # shadows are slow on a CPU renderer
  heatmap: model           # on the ground: model (phi_hat) | target (mu) | truth (phi)
  trail: 30.0              # trail and sample-marker length [s] (at most 240 / N s beyond 8 robots)
  texture: 128             # heat-map texture size [texels], 2..2048 (smooth fields need few)
