"""Low-level control of the robot bodies that are not single integrators: the map from a
method's velocity command u to what a differential-drive robot or a quadrotor can do.

Pure numpy, vectorised over the team; MuJoCo and the ideal backends both call it.

Unicycle (x, y, theta), x_dot = v cos(theta), y_dot = v sin(theta), theta_dot = omega:
- `projection`: the point p = x + l e(theta) a distance l ahead of the axle obeys p_dot = u
  exactly when v = e(theta) . u and omega = e(theta)^perp . u / l (a near-identity
  diffeomorphism: the Robotarium's single-integrator-to-unicycle map);
- `heading`: turn toward u at omega = k wrap(atan2(u) - theta), drive at |u| cos(error) while
  the error is below 90 degrees (turn, then drive).
Quadrotor: a cascade, velocity -> acceleration -> attitude -> body moments (`Cascade`).
"""

from __future__ import annotations

import numpy as np

G = 9.81  # m/s^2


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles to [-pi, pi)."""
    return (a + np.pi) % (2 * np.pi) - np.pi


def projection(e: np.ndarray, u: np.ndarray, lead: float) -> tuple[np.ndarray, np.ndarray]:
    """(v, omega) (N,) that move the point l = `lead` ahead of the axle with velocity u (N, 2),
    for headings given as unit vectors e (N, 2) = (cos theta, sin theta)."""
    c, s = e[:, 0], e[:, 1]
    return c * u[:, 0] + s * u[:, 1], (-s * u[:, 0] + c * u[:, 1]) / lead


def forward(quat: np.ndarray) -> np.ndarray:
    """The unit heading (cos theta, sin theta) (N, 2) of MuJoCo quaternions (N, 4) [w, x, y,
    z]: the body's x axis in the horizontal plane, without trigonometry."""
    w, x, y, z = quat.T
    e = np.empty((len(quat), 2))
    c, s = e.T  # views: the controller calls this at its rate, so few array operations
    np.multiply(2, x * y + w * z, out=s)
    np.subtract(1, 2 * (y * y + z * z), out=c)
    e /= np.sqrt(c * c + s * s)[:, None]
    return e


def heading(theta: np.ndarray, u: np.ndarray, k: float) -> tuple[np.ndarray, np.ndarray]:
    """(v, omega) (N,) of turn-then-drive toward u (N, 2); no motion where u = 0."""
    speed = np.hypot(u[:, 0], u[:, 1])
    err = np.where(speed > 0, wrap(np.arctan2(u[:, 1], u[:, 0]) - theta), 0.0)
    return speed * np.maximum(np.cos(err), 0.0), k * err


def wheels(v: np.ndarray, omega: np.ndarray, radius: float, track: float,
           limit: float) -> tuple[np.ndarray, np.ndarray]:
    """Wheel speeds (left, right) [rad/s] of (v, omega), both scaled down by one factor where
    either would exceed `limit` (the turn's curvature is kept, as the Robotarium does)."""
    half = 0.5 * track * omega
    left, right = (v - half) / radius, (v + half) / radius
    scale = limit / np.maximum(np.maximum(np.abs(left), np.abs(right)), limit)  # 1 within it
    return left * scale, right * scale


def arc(pose: np.ndarray, v: np.ndarray, omega: np.ndarray, dt: float) -> np.ndarray:
    """The kinematic unicycle's exact pose (N, 3) after dt at constant (v, omega)."""
    x, y, th = pose.T
    dth = omega * dt
    small = np.abs(dth) < 1e-9
    # sin(th + dth) - sin(th) = 2 cos(th + dth/2) sin(dth/2), so the chord is v dt sinc(dth/2)
    half = 0.5 * dth
    chord = v * dt * np.where(small, 1.0 - half**2 / 6, np.sin(half) / np.where(small, 1, half))
    mid = th + half
    return np.stack([x + chord * np.cos(mid), y + chord * np.sin(mid), th + dth], axis=1)


def projected_step(pose: np.ndarray, u: np.ndarray, lead: float, dt: float) -> np.ndarray:
    """The exact pose (N, 3) after dt of the unicycle under the projection map with u (N, 2)
    held (l = `lead`): the projected point moves by u dt, and with psi = atan2(u) - theta,
    psi_dot = -(|u| / l) sin(psi), so tan(psi / 2) decays as exp(-|u| t / l)."""
    x, y, th = pose.T
    speed = np.hypot(u[:, 0], u[:, 1])
    phi = np.arctan2(u[:, 1], u[:, 0])
    psi = wrap(phi - th)
    # psi = +-pi is an unstable equilibrium (driving straight backward): it stays there
    psi1 = 2 * np.arctan(np.tan(0.5 * psi) * np.exp(-speed * dt / lead))
    psi1 = np.where(np.abs(psi) >= np.pi - 1e-12, psi, psi1)
    th1 = np.where(speed > 0, phi - psi1, th)
    p = np.stack([x + lead * np.cos(th), y + lead * np.sin(th)], axis=1) + u * dt
    return np.stack([p[:, 0] - lead * np.cos(th1), p[:, 1] - lead * np.sin(th1), th1], axis=1)


def yaw(quat: np.ndarray) -> np.ndarray:
    """Heading of MuJoCo quaternions (N, 4) [w, x, y, z] about the world z axis."""
    w, x, y, z = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def tilt(quat: np.ndarray) -> np.ndarray:
    """Angle [rad] between each body's z axis and the world's, quaternions (..., 4)."""
    return np.arccos(np.clip(1 - 2 * (quat[..., 1] ** 2 + quat[..., 2] ** 2), -1.0, 1.0))


# b_3 = R(q) e_3 as a linear map of the products q_i q_j (row-major, [w, x, y, z]) plus e_3
_B3 = np.zeros((16, 3))
_B3[[7, 2], 0] = 2.0  # 2 (xz + wy)
_B3[11, 1], _B3[1, 1] = 2.0, -2.0  # 2 (yz - wx)
_B3[[5, 10], 2] = -2.0  # 1 - 2 (xx + yy)
_E3 = np.array([0.0, 0.0, 1.0])
_CONJ = np.array([1.0, -1.0, -1.0, 1.0])  # (cp cr, cp sr, sp cr, sp sr) -> q_d's conjugate
# the left-multiplication matrix of a quaternion (w, x, y, z) as indices into
# (w, x, y, z, -x, -y, -z): row r gives the r-th component of (w, x, y, z) q
_LEFT = np.array([0, 4, 5, 6, 1, 0, 6, 2, 2, 3, 0, 4, 3, 5, 1, 0])


class Cascade:
    """A quadrotor's flight controller at a fixed altitude z_ref, in two loops:

        outer (velocity and altitude, at its own rate):
        a_xy = (u - v_xy) / tau_v, |a_xy| <= g tan(tilt_max)
        a_z  = w_z^2 (z_ref - z) - 2 w_z v_z
        f    = m (a + g e_z);  thrust T = f . b_3 in [0, T_max]     (b_3: the body's z axis)
        R_d  = the attitude with b_3 along f and zero yaw (held as the quaternion q_d)
        inner (attitude, faster):
        M    = -J w_a^2 e_R - 2 J w_a w + w x J w

    with e_R = vee(R_d^T R - R^T R_d) / 2 the geometric attitude error of Lee, Leok and
    McClamroch (2010), computed as 2 w_e v_e of the error quaternion q_e = q_d^-1 q (the same
    vector: sin(angle) times the axis); gains from the attitude loop's natural frequency w_a,
    critically damped. With a fast attitude loop the horizontal velocity is a first-order lag
    of u with time constant tau_v.
    """

    def __init__(self, mass: float, inertia: np.ndarray, z_ref: float, tau_v: float,
                 w_att: float, w_z: float, tilt_max: float, thrust_max: float):
        self.m, self.J, self.z_ref = mass, np.asarray(inertia, float), z_ref
        self.kv, self.w_att, self.w_z = 1.0 / tau_v, w_att, w_z
        self.a_max = G * np.tan(tilt_max)
        self.T_max = thrust_max
        J = self.J
        self._k1, self._k2 = -2 * J * w_att**2, -2 * J * w_att
        # omega x J omega for a diagonal J: its i-th component is (J_k - J_j) w_j w_k, with
        # (i, j, k) cyclic
        self._gyro = np.array([J[2] - J[1], J[0] - J[2], J[1] - J[0]])
        self._rows = np.r_[1.0, self._k1][:, None]  # the gains on the rows of q_d^-1's matrix

    def outer(self, pos: np.ndarray, vel: np.ndarray, quat: np.ndarray, u: np.ndarray) -> None:
        """The velocity and altitude loops: sets `thrust` (N,), the desired attitude and
        `tilted` (N,), where the acceleration was cut to the tilt limit."""
        n = len(u)
        if getattr(self, "_w2", None) is None or len(self._w2) != n:
            self._w2 = np.empty((n, 6))
        f = np.empty((n, 3))  # the specific force a + g e_z
        a = f[:, :2]
        np.multiply(self.kv, u - vel[:, :2], out=a)
        norm = np.hypot(a[:, 0], a[:, 1])
        self.tilted = norm > self.a_max
        a *= (self.a_max / np.maximum(norm, self.a_max))[:, None]  # 1 where within the limit
        f[:, 2] = self.w_z**2 * (self.z_ref - pos[:, 2]) - 2 * self.w_z * vel[:, 2] + G
        # b_3 = R(q) e_3 from the products q_i q_j: (2 (xz + wy), 2 (yz - wx), 1 - 2 (xx + yy))
        b3 = (quat[:, :, None] * quat[:, None, :]).reshape(n, 16) @ _B3 + _E3
        thrust = self.m * np.matmul(f[:, None, :], b3[:, :, None])[:, 0, 0]
        self.thrust = np.minimum(np.maximum(thrust, 0.0), self.T_max)
        # q_d: zero yaw, b_3 along f. With pitch p about y then roll r about x (R = Ry Rx),
        # b_3 = (cos r sin p, -sin r, cos r cos p), so (cos p, sin p) ~ (f_z, f_x) and
        # (cos r, sin r) ~ (h, -f_y), h = |(f_x, f_z)|; a half angle's (cos, sin) is the unit
        # vector along (1 + cos, sin), here along (h + f_z, f_x) and (|f| + h, -f_y)
        sq = f * f
        h = np.sqrt(sq[:, 0] + sq[:, 2])
        half = np.empty((n, 2, 2))  # [(cos p/2, sin p/2), (cos r/2, sin r/2)]
        half[:, 0, 0], half[:, 0, 1] = h + f[:, 2], f[:, 0]
        half[:, 1, 0], half[:, 1, 1] = np.hypot(h, f[:, 1]) + h, -f[:, 1]
        half /= np.maximum(np.hypot(half[:, :, 0], half[:, :, 1]), 1e-12)[:, :, None]
        # q_d = q_y(p) q_x(r) = (cp cr, cp sr, sp cr, -sp sr); its conjugate's matrix of
        # q -> q_d^-1 q, so that the attitude loop is one product
        conj = (half[:, 0, :, None] * half[:, 1, None, :]).reshape(n, 4) * _CONJ
        self._L = np.concatenate([conj, -conj[:, 1:]], axis=1).take(_LEFT, axis=1) \
            .reshape(n, 4, 4)
        # and with the gain on its vector rows, the attitude loop's product gives (w_e, k_1 v_e)
        self._Lk = self._L * self._rows

    def inner(self, quat: np.ndarray, omega: np.ndarray,
              out: np.ndarray | None = None) -> np.ndarray:
        """The attitude loop: body moments (N, 3) toward the desired attitude (into `out`,
        where given)."""
        qe = np.matmul(self._Lk, quat[:, :, None])[:, :, 0]
        w2 = self._w2  # omega twice over: the cyclic shifts are slices, not gathers (250 Hz)
        w2[:, :3] = w2[:, 3:] = omega
        # -J (w_a^2 e_R + 2 w_a omega) + omega x J omega, with e_R = 2 w_e v_e
        M = qe[:, :1] * qe[:, 1:] + self._k2 * omega
        return np.add(M, self._gyro * w2[:, 1:4] * w2[:, 2:5], out=out)
