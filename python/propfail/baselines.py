"""The paper's cascaded LQR controller as a policy: `propfail.baselines.LqrPolicy` (the README's
name for `propfail.policies.LqrPolicy`, which documents it)."""

from __future__ import annotations

from .policies.lqr import LqrPolicy
from .policies.observation import as_obs_batch, env_config, episode_mask

__all__ = ["LqrPolicy", "as_obs_batch", "episode_mask", "env_config"]
