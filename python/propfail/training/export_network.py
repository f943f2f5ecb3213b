"""Writes a policy folder's `network.npz` (the actor's weights, torch-free) from its SB3 `model.zip`.

    python -m propfail.training.export_network FOLDER [FOLDER ...]

Every training path that saves a `model.zip` calls `export_network` next to it; this command
re-exports a folder (after retraining it by hand, or for a run folder written before the file
existed). Only feed-forward actor-critic MLPs (SB3's `MlpPolicy` for PPO / A2C, tanh or ReLU) have
a `network.npz`: another policy (SAC's squashed actor, a recurrent one) keeps flying through SB3,
and this says so.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .._arguments import OneLineParser, guarded
from ..policies.paths import read_yaml
from ..policies.network import NETWORK_FILE, NetworkWeights, model_source, save_network, weights_from_state_dict
from ..policies.sb3_model import load_model

__all__ = ["network_weights", "export_network", "main"]

#: torch's activation classes by the name `network.npz` stores.
_ACTIVATIONS = {"Tanh": "tanh", "ReLU": "relu"}


def network_weights(model: Any, source: str = "") -> NetworkWeights:
    """The deterministic actor of an SB3 model as `NetworkWeights`: an `ActorCriticPolicy` with a
    flattening feature extractor, no gSDE, no squashing, a tanh or ReLU MLP (ValueError
    otherwise, saying why)."""
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.torch_layers import FlattenExtractor

    policy = model.policy
    if not isinstance(policy, ActorCriticPolicy) or type(policy).__name__ not in ("ActorCriticPolicy", "MlpPolicy"):
        raise ValueError(f"a {type(policy).__name__} is not a feed-forward actor-critic MLP: it flies through SB3")
    if getattr(policy, "use_sde", False) or getattr(policy, "squash_output", False):
        raise ValueError("a policy with gSDE or squashed outputs flies through SB3")
    if not isinstance(policy.pi_features_extractor, FlattenExtractor):
        raise ValueError(f"feature extractor {type(policy.pi_features_extractor).__name__}: only the flattening one is exported")
    activation = _ACTIVATIONS.get(getattr(policy.activation_fn, "__name__", ""))
    if activation is None:
        raise ValueError(f"activation {policy.activation_fn!r}: only {sorted(_ACTIVATIONS)} are exported")
    state = {k: v.detach().cpu().numpy() for k, v in policy.state_dict().items()}
    weights = weights_from_state_dict(state, activation, source)
    # the exported layers are the actor, in order: one Linear per activation, then the action net
    linears = [m for m in policy.mlp_extractor.policy_net if type(m).__name__ == "Linear"]
    if len(linears) != len(weights.layers) - 1 or len(policy.mlp_extractor.policy_net) != 2 * len(linears):
        raise ValueError("the actor is not Linear-activation pairs followed by the action net")
    return weights


def export_network(folder: str | os.PathLike, model: Any = None) -> Path:
    """Writes `folder/network.npz` from `folder/model.zip` (or `model`, the same one in memory)."""
    folder = Path(folder)
    algo = "ppo"
    cfg = folder / "config.yml"
    if cfg.is_file():
        algo = str(read_yaml(cfg).get("algo", "ppo")).lower()
    if model is None:
        model = load_model(folder / "model.zip", algo)
    return save_network(folder / NETWORK_FILE, network_weights(model, model_source(folder / "model.zip")))


def main(argv: list[str] | None = None) -> int:
    prog = "python -m propfail.training.export_network"
    p = OneLineParser(prog=prog, description=__doc__.split("\n\n")[0])
    p.add_argument("folders", nargs="+", type=Path, help="policy or run folders holding model.zip")
    args = p.parse_args(argv)
    for folder in args.folders:
        if not (folder / "model.zip").is_file():
            p.error(f"{folder}: no model.zip")

    def run() -> int:
        for folder in args.folders:
            print(f"wrote {export_network(folder)}")
        return 0

    return guarded(run, prog)


if __name__ == "__main__":
    raise SystemExit(main())
