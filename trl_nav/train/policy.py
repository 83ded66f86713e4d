"""Loading a policy for inference: the actor of a checkpoint, sized from its recipe, without the trainer.

Nothing here imports TorchRL's collectors, losses or replay buffers, and no env or map is built (the
network's sizes come from the recipe's env config): evaluation, export and the CLI load policies through
:func:`load_actor`; the robot side needs only the exported TorchScript file (``trl_nav.robot``).
"""

from __future__ import annotations

import logging
from dataclasses import replace
from pathlib import Path

from trl_nav.models import make_actor, make_critic
from trl_nav.train.checkpoint import CheckpointError, load_checkpoint
from trl_nav.train.config import TrainConfig
from trl_nav.typed_config import from_dict

log = logging.getLogger(__name__)


def env_config(cfg: TrainConfig):
    """The training env's :class:`~trl_nav.envs.config.NavEnvConfig` of a recipe, without building the env."""
    from trl_nav.envs.scenarios import scenario_config

    return scenario_config(cfg.env.scenario, **cfg.env_options())[0]


def build_models(cfg: TrainConfig, env=None):
    """Actor and critic sized from the env (beams, θ_n, action bounds); without an env, from the recipe's
    env config (no map is loaded)."""
    c = env.base_env.cfg if env is not None else env_config(cfg)
    kw = dict(num_beams=c.num_beams, history=cfg.env.history, low=(c.v_min, -c.w_max), high=(c.v_max, c.w_max),
              range_max=c.range_max)
    actor = make_actor(hidden=cfg.network.actor_hidden, **kw).to(cfg.device)
    critic = make_critic(obs_hidden=cfg.network.critic_obs, joint_hidden=cfg.network.critic_joint, **kw).to(cfg.device)
    return actor, critic


def load_actor(path: str | Path, device: str = "cpu"):
    """The deterministic actor of a checkpoint (shipped or resumable), validated against this env version.

    Returns:
        ``(actor, recipe, checkpoint dict)``: a TensorDict module (``lidar``, ``goal`` → ``action``), the
        :class:`~trl_nav.train.config.TrainConfig` it was trained with, and the raw checkpoint.
    """
    ckpt = load_checkpoint(path)
    cfg = from_dict(TrainConfig, ckpt["config"])
    cfg = replace(cfg, device=device)
    actor, _ = build_models(cfg)  # sized from the recipe: loading a policy builds no env (no map, no pool)
    try:
        actor.load_state_dict(ckpt["actor"])
    except RuntimeError as err:
        raise CheckpointError(f"{path}: actor weights do not match the network of its config ({err})") from None
    actor.eval()
    return actor, cfg, ckpt


def with_policy_strategy(env, names: list[str] | str, policy, cfg: TrainConfig, tracker: str = "gt", **params):
    """:func:`~trl_nav.transforms.strategy.with_strategy` for the policy of recipe ``cfg``: a policy trained with
    ``env.global_path`` gets the path options it was trained with, updated by those ``params`` gives (e.g. another
    ``source``), and a
    warning when the strategy has no ``global_path`` stage (it would see straight-line goals)."""
    from trl_nav.transforms.strategy import PRESETS, with_strategy

    stages = PRESETS.get(names, []) if isinstance(names, str) else list(names)  # unknown presets: with_strategy says
    trained = cfg.env.global_path
    if trained is not None:
        if "global_path" not in stages:
            log.warning("its policy was trained with env.global_path (path goals) but the strategy %s has no "
                        "global_path stage: it sees straight-line goals", names)
        else:
            params = {**params, "global_path": {**dict(trained), **params.get("global_path", {})}}
    return with_strategy(env, names, policy=policy, tracker=tracker, **params)
