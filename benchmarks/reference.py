"""A plain-numpy reference implementation of the simulator's physics. **Not an environment.**

It exists for two reasons:

1. A cross-check of the Rust core (`propfail._core`): the same model written independently,
   batched over N vehicles with numpy (see `tests/test_reference.py`).
2. The baseline of `benchmarks/throughput.py`: what batched numpy achieves on the same model.

Only the physics is here: no reward, observation, termination, reset or randomisation. The model
is the default one of the envs, the paper's rigid-body model (Mueller & D'Andrea, ICRA 2014,
Section II) with no optional drag terms:

- translation (1): ``m d'' = R z f_sum + m g``, ``g = (0, 0, -||g||)``;
- rotation (4) with (5)-(8), propeller accelerations neglected as in (12)-(14):
  ``I^B omega' = tau - omega x (I^T omega + (0, 0, I_zz^P omega_sum))`` with a general diagonal
  inertia, ``I^B = I^T - 4 I^P``, moments ``tau = ((f2 - f4) l, (f3 - f1) l,
  kappa_tau (f1 - f2 + f3 - f4) - gamma r)`` ((8), (9), (11));
- thrust (10): ``f_i = kappa_f omega_i^2``; propellers 1 and 3 spin with negative speed;
- attitude: unit quaternion body-to-inertial (w, x, y, z), ``q' = 1/2 q (x) (0, omega)``;
- motors: first-order lag on the signed speed, ``omega_i' = (cmd_i - omega_i) / sigma_mot``
  (``sigma_mot = 0``: ideal motors, speeds set to the command at the start of each step);
- classical RK4 with the command held over the step, quaternion renormalised after each step.

State layout, (N, 17) float64, the same as `BatchEnv.states()`: ``[0:3]`` position (m,
inertial, z up), ``[3:6]`` velocity (m/s), ``[6:10]`` quaternion (w, x, y, z), ``[10:13]`` body
rates p, q, r (rad/s), ``[13:17]`` signed propeller speeds (rad/s). Lost propellers have speed
and command 0.

Internally the arrays are used transposed, (17, N), so that each component is a contiguous row.

Example::

    from propfail import Vehicle
    from reference import Reference  # (benchmarks/ on sys.path)
    ref = Reference(Vehicle.paper(), lost=(4,), physics_dt=0.001)
    X = ref.hover_state(n=64, height=10.0)
    X = ref.step(X, actions, substeps=10)     # actions (64, 4) in [-1, 1]
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np

__all__ = ["Params", "Reference", "derivative", "rk4_step", "thrust_commands", "speed_commands", "step", "lost_mask"]

POS, VEL, QUAT, OMEGA, PROP = 0, 3, 6, 10, 13
STATE_DIM = 17
#: Sense of rotation of propellers 1-4: 1 and 3 negative (Fig. 2B, eq. (23)).
SPIN = np.array([-1.0, 1.0, -1.0, 1.0])

_FIELDS = ("mass", "arm_length", "kappa_f", "kappa_tau", "gamma", "f_min", "f_max", "sigma_mot", "gravity")


@dataclass(frozen=True)
class Params:
    """Vehicle constants as floats (one vehicle for all rows) or (N,) arrays (one per row)."""

    mass: Any
    arm_length: Any
    ixx_t: Any
    iyy_t: Any
    izz_t: Any
    ixx_p: Any
    izz_p: Any
    kappa_f: Any
    kappa_tau: Any
    gamma: Any
    f_min: Any
    f_max: Any
    sigma_mot: Any
    gravity: Any

    @staticmethod
    def from_vehicle(vehicle: Any) -> "Params":
        """From a `propfail.Vehicle` or a dict with its field names."""
        d = vehicle if isinstance(vehicle, dict) else vehicle.to_dict()
        it, ip = d["inertia_total"], d["prop_inertia"]
        return Params(
            ixx_t=float(it[0]), iyy_t=float(it[1]), izz_t=float(it[2]), ixx_p=float(ip[0]), izz_p=float(ip[1]),
            **{k: float(d[k]) for k in _FIELDS},
        )

    @staticmethod
    def from_vehicles(vehicles: Iterable[Any]) -> "Params":
        """One vehicle per row (e.g. `BatchEnv.vehicles()` after randomisation)."""
        ps = [Params.from_vehicle(v) for v in vehicles]
        return Params(**{k: np.array([getattr(p, k) for p in ps]) for k in Params.__dataclass_fields__})

    # Derived constants.
    @property
    def ixx_b(self) -> Any:
        return self.ixx_t - 4.0 * self.ixx_p

    @property
    def iyy_b(self) -> Any:
        return self.iyy_t - 4.0 * self.ixx_p

    @property
    def izz_b(self) -> Any:
        return self.izz_t - 4.0 * self.izz_p


def lost_mask(lost: Sequence[int] | None) -> np.ndarray:
    """Boolean (4,) mask from 1-based propeller numbers as in Fig. 2."""
    m = np.zeros(4, dtype=bool)
    for p in lost or ():
        if p not in (1, 2, 3, 4):
            raise ValueError(f"lost: propeller numbers must be in 1..4, got {p!r}")
        m[p - 1] = True
    return m


def _inv_sigma(p: Params) -> Any:
    s = np.asarray(p.sigma_mot, dtype=np.float64)
    return np.where(s > 0.0, 1.0 / np.where(s > 0.0, s, 1.0), 0.0)


def _derivative_t(p: Params, xt: np.ndarray, cmd_t: np.ndarray, inv_sigma: Any) -> np.ndarray:
    """Right-hand side on transposed arrays: xt (17, N), cmd_t (4, N) -> (17, N)."""
    vx, vy, vz = xt[VEL], xt[VEL + 1], xt[VEL + 2]
    qw, qx, qy, qz = xt[QUAT], xt[QUAT + 1], xt[QUAT + 2], xt[QUAT + 3]
    wp, wq, wr = xt[OMEGA], xt[OMEGA + 1], xt[OMEGA + 2]
    w = xt[PROP:PROP + 4]

    f = p.kappa_f * (w * w)  # (10), (4, N)
    f1, f2, f3, f4 = f[0], f[1], f[2], f[3]
    f_sum = f1 + f2 + f3 + f4
    w_sum = w[0] + w[1] + w[2] + w[3]

    dx = np.empty_like(xt)
    # (1): body z axis in the inertial frame is the third column of R.
    a = f_sum / p.mass
    dx[POS] = vx
    dx[POS + 1] = vy
    dx[POS + 2] = vz
    dx[VEL] = 2.0 * (qx * qz + qw * qy) * a
    dx[VEL + 1] = 2.0 * (qy * qz - qw * qx) * a
    dx[VEL + 2] = (1.0 - 2.0 * (qx * qx + qy * qy)) * a - p.gravity
    # q' = 1/2 q (x) (0, omega)
    dx[QUAT] = 0.5 * (-qx * wp - qy * wq - qz * wr)
    dx[QUAT + 1] = 0.5 * (qw * wp + qy * wr - qz * wq)
    dx[QUAT + 2] = 0.5 * (qw * wq + qz * wp - qx * wr)
    dx[QUAT + 3] = 0.5 * (qw * wr + qx * wq - qy * wp)
    # (4), (7), (8), (9), (11): tau - omega x H, H = I^T omega + (0, 0, I_zz^P omega_sum).
    hx = p.ixx_t * wp
    hy = p.iyy_t * wq
    hz = p.izz_t * wr + p.izz_p * w_sum
    l = p.arm_length
    tau_x = (f2 - f4) * l
    tau_y = (f3 - f1) * l
    tau_z = p.kappa_tau * (f1 - f2 + f3 - f4) - p.gamma * wr
    dx[OMEGA] = (tau_x - (wq * hz - wr * hy)) / p.ixx_b
    dx[OMEGA + 1] = (tau_y - (wr * hx - wp * hz)) / p.iyy_b
    dx[OMEGA + 2] = (tau_z - (wp * hy - wq * hx)) / p.izz_b
    # Motors: first-order lag on speed.
    dx[PROP:PROP + 4] = (cmd_t - w) * inv_sigma
    return dx


def _as_t(a: np.ndarray, cols: int, name: str) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if a.ndim == 1:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != cols:
        raise ValueError(f"{name}: expected shape (N, {cols}), got {a.shape}")
    return np.ascontiguousarray(a.T)


def _normalize_quaternion_t(xt: np.ndarray) -> None:
    q = xt[QUAT:QUAT + 4]
    n = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    ok = (n > 0.0) & np.isfinite(n)
    q /= np.where(ok, n, 1.0)


def _rk4_t(p: Params, xt: np.ndarray, cmd_t: np.ndarray, dt: float, inv_sigma: Any) -> np.ndarray:
    ideal = np.asarray(inv_sigma) == 0.0
    if np.any(ideal):
        # sigma_mot = 0: speeds follow the command instantly.
        xt = xt.copy()
        xt[PROP:PROP + 4] = np.where(ideal, cmd_t, xt[PROP:PROP + 4])
    h = 0.5 * dt
    k1 = _derivative_t(p, xt, cmd_t, inv_sigma)
    k2 = _derivative_t(p, xt + h * k1, cmd_t, inv_sigma)
    k3 = _derivative_t(p, xt + h * k2, cmd_t, inv_sigma)
    k4 = _derivative_t(p, xt + dt * k3, cmd_t, inv_sigma)
    k2 += k3
    k2 *= 2.0
    k2 += k1
    k2 += k4
    k2 *= dt / 6.0
    out = xt + k2
    _normalize_quaternion_t(out)
    return out


def derivative(params: Params, X: np.ndarray, speed_cmd: np.ndarray) -> np.ndarray:
    """d(state)/dt, (N, 17), for states X (N, 17) and signed speed commands (N, 4) (rad/s).
    A single (17,) state with a (4,) command gives a (17,) result."""
    single = np.ndim(X) == 1
    out = _derivative_t(params, _as_t(X, STATE_DIM, "X"), _as_t(speed_cmd, 4, "speed_cmd"), _inv_sigma(params)).T
    return out[0] if single else out


def rk4_step(params: Params, X: np.ndarray, speed_cmd: np.ndarray, dt: float) -> np.ndarray:
    """One RK4 step of `dt` (s) with the command held, quaternion renormalised. (N, 17) -> (N, 17)."""
    single = np.ndim(X) == 1
    out = _rk4_t(params, _as_t(X, STATE_DIM, "X"), _as_t(speed_cmd, 4, "speed_cmd"), dt, _inv_sigma(params)).T
    return out[0] if single else np.ascontiguousarray(out)


def thrust_commands(params: Params, actions: np.ndarray) -> np.ndarray:
    """Normalised actions (N, 4), clipped to [-1, 1], mapped linearly to [f_min, f_max] (N)."""
    a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
    f_min = np.asarray(params.f_min, dtype=np.float64)[..., None] if np.ndim(params.f_min) else params.f_min
    f_max = np.asarray(params.f_max, dtype=np.float64)[..., None] if np.ndim(params.f_max) else params.f_max
    return f_min + 0.5 * (a + 1.0) * (f_max - f_min)


def speed_commands(params: Params, lost: np.ndarray, f_cmd: np.ndarray) -> np.ndarray:
    """Signed speed commands (rad/s) for thrust commands (N, 4) saturated to [f_min, f_max];
    0 for lost propellers (`lost`: boolean (4,) or (N, 4) mask)."""
    col = lambda v: np.asarray(v, dtype=np.float64)[..., None] if np.ndim(v) else v  # noqa: E731
    f = np.minimum(np.maximum(np.asarray(f_cmd, dtype=np.float64), col(params.f_min)), col(params.f_max))
    w = SPIN * np.sqrt(np.maximum(f, 0.0) / col(params.kappa_f))
    return np.where(lost, 0.0, w)


def step(params: Params, X: np.ndarray, actions: np.ndarray, substeps: int, lost: np.ndarray, dt: float) -> np.ndarray:
    """One control period: actions (N, 4) in [-1, 1] held over `substeps` RK4 steps of `dt`."""
    cmd = speed_commands(params, lost, thrust_commands(params, actions))
    inv_sigma = _inv_sigma(params)
    xt = _as_t(X, STATE_DIM, "X")
    cmd_t = np.ascontiguousarray(cmd.T)
    for _ in range(int(substeps)):
        xt = _rk4_t(params, xt, cmd_t, dt, inv_sigma)
    return np.ascontiguousarray(xt.T)


class Reference:
    """The numpy reference model for one vehicle (or one per row) and a fixed lost set.

    `vehicle`: a `propfail.Vehicle`, a dict of its fields, a list of those (one per row), or
    `Params`. `lost`: 1-based propeller numbers. `physics_dt`: the RK4 step (s).
    """

    def __init__(self, vehicle: Any, lost: Sequence[int] = (), physics_dt: float = 0.001):
        if isinstance(vehicle, Params):
            self.params = vehicle
        elif isinstance(vehicle, (list, tuple)):
            self.params = Params.from_vehicles(vehicle)
        else:
            self.params = Params.from_vehicle(vehicle)
        self.lost = lost_mask(lost)
        self.physics_dt = float(physics_dt)
        self._inv_sigma = _inv_sigma(self.params)

    def derivative(self, X: np.ndarray, speed_cmd: np.ndarray) -> np.ndarray:
        return derivative(self.params, X, speed_cmd)

    def rk4_step(self, X: np.ndarray, speed_cmd: np.ndarray) -> np.ndarray:
        return rk4_step(self.params, X, speed_cmd, self.physics_dt)

    def speed_commands(self, actions: np.ndarray) -> np.ndarray:
        """Normalised actions (N, 4) -> signed speed commands (N, 4), as the envs map them."""
        return speed_commands(self.params, self.lost, thrust_commands(self.params, actions))

    def step(self, X: np.ndarray, actions: np.ndarray, substeps: int = 10) -> np.ndarray:
        """Advances states X (N, 17) one control period of `substeps` physics steps."""
        return step(self.params, X, actions, substeps, self.lost, self.physics_dt)

    def hover_state(self, n: int, height: float = 10.0) -> np.ndarray:
        """N level hover states at (0, 0, height) on four propellers (m g / 4 each), with the
        lost propellers' speeds set to 0 (the state right after the failure)."""
        p = self.params
        f = np.clip(np.asarray(p.mass * p.gravity / 4.0, dtype=np.float64), p.f_min, p.f_max)
        X = np.zeros((n, STATE_DIM))
        X[:, POS + 2] = height
        X[:, QUAT] = 1.0
        w = SPIN * np.sqrt(np.asarray(f / p.kappa_f, dtype=np.float64))[..., None]
        X[:, PROP:PROP + 4] = np.where(self.lost, 0.0, w)
        return X
