"""The single environment. Physics, reward and termination live in Rust (`propfail._core`);
this class only adapts the core's one-env batch to `gymnasium.Env`."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from .._core import REASONS, BatchEnv
from ._config import action_space, build_config, observation_space
from ._lifecycle import CoreEnvLifecycle, RenderModes, as_action, check_render_mode, core_seed, make_call, reset_options, seed_value
from ..render import EnvView  # (pygame only when a view is made)
from ..render.frame import parse_size


class QuadrocopterEnv(CoreEnvLifecycle, gym.Env):
    """A quadrocopter hovering until it loses propellers, after Mueller & D'Andrea (ICRA 2014).

    ## Description
    The nonlinear model of the paper's Section II: translation (1), the rigid body with the
    propellers' angular momentum (4)-(8), linear yaw drag (11), thrust and reaction torque
    (9)-(10) with each propeller's sense of rotation, and first-order motors (time constant
    `sigma_mot`) with commands saturated to `[f_min, f_max]`. RK4 at `physics_dt` (default
    1 ms, the paper's 1 kHz), the action held over the control period. At `failure_time` the
    propellers in `lost` stop: zero speed, thrust and torque. The task: hold the setpoint.

    ## Action Space
    `Box(-1, 1, (4,), float32)`: per-propeller thrust command, mapped linearly to
    `[f_min, f_max]` (N) and clipped; commands to lost propellers are ignored. The command is a
    motor speed set-point; the thrust follows it with the motor lag.

    ## Observation Space
    `Box(26,)`, float32:

    | index   | observation                                         | unit  |
    |---------|-----------------------------------------------------|-------|
    | 0:3     | position minus setpoint, inertial frame, z up        | m     |
    | 3:6     | velocity, inertial frame                             | m/s   |
    | 6:15    | rotation matrix body-to-inertial, row-major          | -     |
    | 15:18   | body rates p, q, r (`omega_body`)                    | rad/s |
    | 18:22   | current thrust of propellers 1-4 (from motor speed)  | N     |
    | 22:26   | lost mask of propellers 1-4 (1.0 = lost)             | -     |

    Propellers are numbered as in the paper's Fig. 2: 1 at +x, 2 at +y, 3 at -x, 4 at -y;
    1 and 3 spin with negative speed.

    ## Rewards
    Per step: `dt * (alive - pos * min(|e|, pos_clip) - vel * min(|v|, vel_clip)
    - tilt * (1 - n_up) - action * mean(a^2))` with `e` the position error, `v` the velocity,
    `n_up` the vertical component of the body z axis; minus `crash` once on termination.
    Weights from `reward` (defaults: alive 1, pos 0.04, vel 0.01, tilt 0, action 0, crash 10,
    pos_clip 10 m, vel_clip 20 m/s; `LoseThree-v0` uses pos 0.004 with pos_clip 100 m so the
    altitude lost in the fall still counts). The shaping never outweighs `alive`, so staying
    airborne always pays. Scaling by `dt` makes returns independent of the control rate.

    ## Starting State
    `start="hover"`: level hover at `(0, 0, start_height)` with all four propellers at m g / 4
    (with a yaw split if `start_yaw_rate` != 0), plus uniform perturbations: position
    `init_pos_max` (m), tilt up to `init_tilt_max` (rad), rates `init_rate_max` (rad/s),
    velocity `init_vel_max` (m/s) per axis, random heading if `random_yaw`, and mass and
    inertia scaled by draws from `mass_scale` / `inertia_scale` ranges.
    `start="periodic"`: on the periodic solution of the lost set (Section III), primary axis up.
    `start_offset` (m) shifts the start from the setpoint.

    ## Episode End
    Terminated on ground contact (`ground="crash"`, or a touch-down faster than
    `max_landing_speed` with `ground="contact"`), on leaving the box `|d - setpoint| <= bounds`,
    or on a diverged state (non-finite, or |omega_body| > `max_body_rate`; the last finite state
    is kept). `info["termination"]` names the reason. Truncated after `max_episode_steps`
    (default `episode_seconds * control_hz`).

    ## Arguments
    `lost` (tuple of 1..4), `failure_time` (s), `vehicle` (preset name, dict or `Vehicle`),
    `f_max` (N), `control_hz` (default 100), `physics_dt` (s, default 0.001), `start_height`
    (m), `episode_seconds`, `max_episode_steps`, `setpoint` (m, default the start position),
    `start`, `periodic_rho`, `start_offset`, `start_yaw_rate` (rad/s, value or range),
    `init_*`, `random_yaw`, `mass_scale`, `inertia_scale`, `reward` (dict), `bounds` (m),
    `max_body_rate` (rad/s), `linear_drag` (N s/m) and `rotational_damping` (N m s/rad) (both
    0: the paper's model), `rigid_body` ("paper" or "exact", see erratum 8 of docs/errata.md),
    `ground` ("crash" or "contact"), `max_landing_speed` (m/s).

    ## Vectorized environment
    `gymnasium.make_vec(id, num_envs)` returns `QuadrocopterVectorEnv`, a native batch stepped
    in Rust with rayon. Env i seeded with `seed + i` equals this env seeded with `seed + i`.

    ## Rendering
    `render_mode="rgb_array"`: `render()` returns a `(render_size, render_size, 3)` uint8 frame
    (default 480; an int or a `(width, height)` pair of ints, each in [16, 4096]); `"human"`: a
    window, updated every step at `render_fps`. Drawn with pygame-ce by `propfail.render` (the
    `render` extra) from the true state and setpoint. `render()` after `close()` raises
    `gymnasium.error.ClosedEnvironmentError`, as `step` and `reset` do.

    ## Copies
    `copy.copy`, `copy.deepcopy` and pickling give a full, independent copy: the simulator's
    state and random streams (the copy continues bit-identically) and the render trail.
    `gym.make` returns the env itself (no wrapper unless asked for, e.g. a `TimeLimit` for
    `max_episode_steps`), so `copy.copy(gym.make(id))` is such a copy; as gymnasium's own
    envs, it refuses `step` and `render` before the first `reset` (ResetNeeded). A gymnasium
    wrapper's `copy.copy` is shallow (its copy wraps the same env): copy a wrapped env with
    `copy.deepcopy`.

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": RenderModes(["rgb_array", "human"])}

    def __init__(self, render_mode: str | None = None, render_size: Any = 480, **kwargs: Any):
        check_render_mode(render_mode, self.metadata["render_modes"])
        parse_size(render_size)
        self.render_mode = render_mode
        self._render_size = render_size
        made, steps = make_call()
        self._order_enforced = made
        self._has_reset = False
        if steps is not None and "max_episode_steps" not in kwargs:
            kwargs = {**kwargs, "max_episode_steps": steps}
        self.config = build_config(**kwargs)
        self._batch = BatchEnv(self.config, 1, 0)
        self._view: Any = self._make_view() if render_mode is not None else None
        self._seeded = False
        self.observation_space = observation_space(self.config)
        self.action_space = action_space()
        self.metadata = {**self.metadata, "render_fps": self.config.control_hz}

    def _make_view(self) -> Any:
        return EnvView(self._batch, self.config, self.render_mode, size=self._render_size, fps=self.config.control_hz)

    @property
    def batch(self) -> BatchEnv:
        """The underlying one-env core batch (states, setpoint changes)."""
        return self._batch

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self._check_open()
        seed = seed_value(seed)
        reset_options(options, ())
        super().reset(seed=seed)
        obs = self._batch.reset(core_seed(self, seed, self._seeded))
        self._seeded = True
        self._has_reset = True
        if self._view is not None:
            self._view.on_reset()
        return obs[0], self._truth()

    def _truth(self) -> dict[str, Any]:
        """What really failed, for metrics and tests (never part of the observation):
        per-propeller effectiveness (1 = intact) and failure time (s; inf while intact), as
        tuples of 4 floats."""
        eff, times = self._batch.truth()
        return {"effectiveness": tuple(eff[0].tolist()), "failure_time": tuple(times[0].tolist())}

    def step(self, action: Any):
        # The checks of `_check_open` / `_check_reset` inline and the array passed as it is:
        # a step is a couple of microseconds, of which each Python call is a tenth.
        if self._closed or not self._has_reset:
            self._check_open()
            self._check_reset("step")
        if type(action) is not np.ndarray:
            action = as_action(action, "action")
        obs, reward, terminated, truncated, reason, eff, times = self._batch.step_single(action)
        # The truth tuples are immutable and the core hands out the same ones while they hold.
        info = {"effectiveness": eff, "failure_time": times}
        if terminated:
            info["termination"] = REASONS[reason]
        if self._view is not None:
            self._view.on_step()
        return obs, reward, terminated, truncated, info

    def render(self) -> Any:
        """The current frame (`rgb_array`), or draws it in the window (`human`, returns None)."""
        self._check_open()
        self._check_reset("render")
        if self._view is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        return self._view.render()

    def close(self) -> None:
        self._mark_closed()
