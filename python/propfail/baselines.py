"""The paper's cascaded LQR controller as a policy: `propfail.baselines.LqrPolicy` (the README's
name for `propfail.policies.LqrPolicy`, which documents it), and the baseline for the whole flight,
`propfail.baselines.RecoveryController` (healthy hover, failure detection, the paper's LQR for the
identified case; `propfail.policies.recovery`)."""

from __future__ import annotations

from .policies.lqr import LqrPolicy
from .policies.recovery import RecoveryController
from .policies.observation import as_obs_batch, env_config, episode_mask

__all__ = ["LqrPolicy", "RecoveryController", "as_obs_batch", "episode_mask", "env_config"]
