"""Policies with SB3's `predict(obs, state=None, episode_start=None, deterministic=True)` call
shape, all on one base (`Policy`, `propfail.policies.base`) that owns the memory per env:

- `LqrPolicy`: the paper's cascaded LQR (`lqr`);
- `RecoveryController`: the whole flight: healthy hover, failure detection and identification,
  then the paper's LQR for the identified case (`recovery`);
- `LearnedPolicy`: a shipped SB3 model with its observation normalisation (`ObsNormalizer`),
  optionally a correction to the LQR (`ResidualLqr`) (`learned`);
- `propfail.spinup.SpinUpPolicy`: the searched three-lost spin-up schedule;
- `LatchedHandover`: the hand-over to the LQR the residual and spin-up policies share
  (`handover`).

`load_policy(env_id, path=None)` turns a shipped or run folder into one of them (`loading`).
Importing this package needs neither torch nor stable-baselines3; loading an SB3 policy does.
"""

from __future__ import annotations

from .base import EnvMemory, Policy
from .handover import LatchedHandover
from .learned import LearnedPolicy, ObsNormalizer, ResidualLqr
from .loading import POLICY_ENV_VAR, POLICY_ROOT, load_policy, policy_dir, policy_root
from .lqr import LqrPolicy
from .observation import as_obs_batch, env_config, episode_mask, up_in_body
from .recovery import RecoveryController

__all__ = [
    "EnvMemory", "Policy", "LqrPolicy", "RecoveryController", "LearnedPolicy", "ObsNormalizer", "ResidualLqr", "LatchedHandover",
    "POLICY_ROOT", "POLICY_ENV_VAR", "policy_root", "policy_dir", "load_policy", "as_obs_batch", "episode_mask", "env_config", "up_in_body",
]
