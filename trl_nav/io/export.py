"""Export the deterministic actor as a plain-tensor module: TorchScript (.ts), torch.export (.pt2), ONNX.

The exported module takes one observation tensor ``(B, θ_n·(N + 2))`` laid out as
``[lidar frames (θ_n·N) [m], goal frames (θ_n·2) = (distance [m], bearing [rad])]`` — raw units, the
normalisation is frozen inside — and returns ``(B, 2)`` = (v [m/s], ω [rad/s]). A JSON sidecar
describes the layout so the robot side needs only torch (or onnxruntime).
"""

from __future__ import annotations

import json
from pathlib import Path

import torch
from torch import nn

from trl_nav.envs.config import ENV_VERSION
from trl_nav.io.results import atomic_write_text
from trl_nav.models.networks import ActorNet

FORMATS = ("torchscript", "export", "onnx")
SUFFIX = {"torchscript": ".ts", "export": ".pt2", "onnx": ".onnx"}


class DeployableActor(nn.Module):
    """``obs (B, θ_n·(N + 2)) → action (B, 2)`` around a trained :class:`ActorNet` (eval mode, frozen)."""

    def __init__(self, actor: ActorNet, num_beams: int, history: int) -> None:
        super().__init__()
        self.actor = actor.eval()
        self.split = history * num_beams
        for p in self.parameters():
            p.requires_grad_(False)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """The deterministic action for a batch of flat observations."""
        return self.actor(obs[:, : self.split], obs[:, self.split:])


def sidecar(cfg, env_cfg) -> dict:
    """The input/output layout of an exported actor."""
    return {
        "env_version": ENV_VERSION,
        "input": {"name": "obs", "layout": ["lidar (history x beams) [m], oldest frame first",
                                            "goal (history x (distance [m], bearing [rad])), oldest first"],
                  "beams": env_cfg.num_beams, "fov_deg": env_cfg.fov_deg, "range_max_m": env_cfg.range_max,
                  "history": cfg.env.history, "size": cfg.env.history * (env_cfg.num_beams + 2),
                  "normalisation": {"lidar": f"r / {env_cfg.range_max}", "goal_distance": "d / 10",
                                    "goal_bearing": "theta / pi"},
                  "beam_angles": "linspace(-fov/2, +fov/2, beams) relative to the heading, CCW positive"},
        "output": {"name": "action", "v_mps": [env_cfg.v_min, env_cfg.v_max], "omega_radps": [-env_cfg.w_max,
                                                                                          env_cfg.w_max]},
        "dt_s": env_cfg.dt,
    }


def export_actor(checkpoint: str | Path, fmt: str, out: str | Path) -> tuple[Path, Path]:
    """Write the actor of ``checkpoint`` as ``fmt`` to ``out`` plus ``out + '.json'``; returns both paths."""
    from trl_nav.envs.config import NavEnvConfig
    from trl_nav.envs.scenarios import scenario_config
    from trl_nav.train.ddpg import load_actor

    if fmt not in FORMATS:
        raise ValueError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    actor_mod, cfg, _ = load_actor(checkpoint)
    env_cfg, _ = scenario_config(cfg.env.scenario, **cfg.env.overrides) if cfg.env.scenario else (NavEnvConfig(), {})
    net: ActorNet = actor_mod.module
    model = DeployableActor(net, env_cfg.num_beams, cfg.env.history)
    example = torch.rand(2, cfg.env.history * (env_cfg.num_beams + 2)) * 4.0
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    if fmt == "torchscript":
        torch.jit.save(torch.jit.script(model), str(tmp))
    elif fmt == "export":
        batch = torch.export.Dim("batch", min=1, max=4096)
        ep = torch.export.export(model, (example,), dynamic_shapes={"obs": {0: batch}})
        torch.export.save(ep, str(tmp))
    else:
        torch.onnx.export(model, (example,), str(tmp), input_names=["obs"], output_names=["action"],
                          dynamic_axes={"obs": {0: "batch"}, "action": {0: "batch"}}, dynamo=False)
    tmp.replace(out)
    side = atomic_write_text(str(out) + ".json", json.dumps({**sidecar(cfg, env_cfg), "format": fmt,
                                                             "checkpoint": str(checkpoint)}, indent=1))
    return out, side
