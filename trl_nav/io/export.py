"""Export the deterministic actor as a plain-tensor module: TorchScript (.ts), torch.export (.pt2), ONNX.

The exported module takes one observation tensor ``(B, θ_n·(N + 2))`` laid out as
``[lidar frames (θ_n·N) [m], goal frames (θ_n·2) = (distance [m], bearing [rad])]`` — raw units, the
normalisation is frozen inside — and returns ``(B, 2)`` = (v [m/s], ω [rad/s]). A JSON sidecar
describes the layout so the robot side needs only torch (or onnxruntime).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import torch
from torch import nn

from trl_nav.envs.config import ENV_VERSION
from trl_nav.io.results import atomic_write_text
from trl_nav.models.networks import ActorNet
from trl_nav.sim.lidar import beam_angles, cast_rays
from trl_nav.transforms.collision_monitor import CollisionMonitor, monitored_command
from trl_nav.transforms.pedestrian_propagation import app_circles
from trl_nav.transforms.social_force_delta import collision_prediction_force, force_to_delta, obstacle_force
from trl_nav.transforms.strategy import check_params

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
    from trl_nav.train.policy import load_actor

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


class PlannerPipeline(nn.Module):
    """The evaluated inference pipeline as one plain-tensor module: APP circles → actor → SFM delta → clip
    (→ the collision monitor, with ``monitor``).

    ``forward(scan, goal, rel_pos, rel_vel, mask, robot_vel) -> (B, 2)``: ``scan`` (B, N) [m] (already
    resampled to the policy layout, θ_n = 1), ``goal`` (B, 2) = (distance [m], bearing [rad]),
    tracked agents in the robot frame (``rel_vel`` = agent velocity − robot velocity), ``robot_vel``
    (B, 2) the last executed (v, ω). Scriptable; AT and ARP are not included (AT keeps per-robot
    sequence state and ARP rolls the policy forward: run them from ``trl_nav.transforms``).
    """

    if TYPE_CHECKING:  # buffers (register_buffer), for the type checker; TorchScript must not see them
        angles: torch.Tensor
        low: torch.Tensor
        high: torch.Tensor

    def __init__(self, actor: ActorNet, app: bool = True, sfm: bool = True, range_max: float = 5.0,
                 num_beams: int = 64, fov_deg: float = 220.0, dt: float = 0.2, low=(-0.2, -1.0),
                 high=(1.0, 1.0), obstacle: dict | None = None, app_max_noise_m: float = 0.0,
                 monitor: dict | None = None) -> None:
        super().__init__()
        self.actor = actor.eval()
        self.use_app, self.use_sfm = app, sfm
        self.app_max_noise_m = float(app_max_noise_m)  # APP's noise gate (PedestrianPropagation.max_noise_m)
        # The static-obstacle term of the hybrid model (SPEC §4.4; SocialForceDelta's obstacle_* values).
        o = {"a": 0.0, "b": 0.2, "d_max": 1.0, "aggregation": "beams", "nearest": 3, "theta_ref": 1.0,
             "robot_radius": 0.3, **(obstacle or {})}
        self.obs_a, self.obs_b, self.obs_d_max = float(o["a"]), float(o["b"]), float(o["d_max"])
        self.obs_aggregation, self.obs_nearest = str(o["aggregation"]), int(o["nearest"])
        self.obs_theta_ref, self.robot_radius = float(o["theta_ref"]), float(o["robot_radius"])
        self.range_max, self.dt = float(range_max), float(dt)
        # The collision monitor last on the command (CollisionMonitor's options, its defaults and checks; None: none).
        self.use_monitor = monitor is not None
        mon = CollisionMonitor(**(monitor or {}), robot_radius=self.robot_radius, range_max=self.range_max,
                               num_beams=num_beams, fov_deg=fov_deg)
        self.mon_radius, self.mon_horizon, self.mon_step = mon.radius, mon.horizon, mon.step_s
        self.mon_min_turn, self.mon_max_noise = mon.min_turn_scale, mon.max_noise_m
        self.register_buffer("angles", beam_angles(num_beams, fov_deg))
        self.register_buffer("low", torch.tensor(low, dtype=torch.float32))
        self.register_buffer("high", torch.tensor(high, dtype=torch.float32))
        for p in self.parameters():
            p.requires_grad_(False)

    def forward(self, scan: torch.Tensor, goal: torch.Tensor, rel_pos: torch.Tensor, rel_vel: torch.Tensor,
                mask: torch.Tensor, robot_vel: torch.Tensor) -> torch.Tensor:
        """(v, ω) ``(B, 2)`` for one control step."""
        lidar = scan
        if self.use_app:
            circles = app_circles(rel_pos, rel_vel, mask, robot_vel[:, 0], scan, self.angles,
                                  range_max=self.range_max, max_noise_m=self.app_max_noise_m)
            b = scan.shape[0]
            zeros = torch.zeros(b, 2, dtype=scan.dtype, device=scan.device)
            far = torch.full((b, 1, 4), 1e6, dtype=scan.dtype, device=scan.device)
            lidar = torch.minimum(scan, cast_rays(zeros, zeros[:, 0], self.angles, self.range_max, far, circles))
        action = self.actor(lidar, goal)
        if self.use_sfm:
            force = collision_prediction_force(rel_pos, rel_vel, mask, robot_vel[:, 0])
            if self.obs_a > 0:  # from the real scan, not APP's circles
                force = force + obstacle_force(scan, self.angles, self.robot_radius, self.obs_a, self.obs_b,
                                               self.obs_d_max, self.obs_aggregation, self.obs_nearest,
                                               self.obs_theta_ref)
            action = action + force_to_delta(force, action, self.dt)
            action = torch.maximum(torch.minimum(action, self.high), self.low)
        if self.use_monitor:  # CollisionMonitor on the real scan, last
            action = monitored_command(action, scan, self.angles, self.range_max, self.mon_radius, self.mon_horizon,
                                       self.mon_step, self.mon_min_turn, self.mon_max_noise)
        return action


#: SocialForceDelta's obstacle options → the pipeline's ``obstacle`` keys (those of :func:`obstacle_force`).
_OBSTACLE_KEYS = {"obstacle_a": "a", "obstacle_b": "b", "obstacle_d_max": "d_max",
                  "obstacle_aggregation": "aggregation", "obstacle_nearest": "nearest",
                  "obstacle_theta_ref": "theta_ref"}


def pipeline_options(stages: list[str], params: dict) -> dict:
    """:func:`export_pipeline`'s options for an evaluated model (its strategy stages and ``params``, as in an eval
    recipe), or ``ValueError`` naming what the pipeline cannot run: it holds APP, the actor and the hybrid
    model's delta with the paper's force constants, its obstacle term and APP's noise gate."""
    extra = [n for n in stages if n not in ("app", "sfm_delta", "collision_monitor")]
    if extra:
        raise ValueError(f"the exported pipeline runs app, sfm_delta and collision_monitor around the actor; stages "
                         f"{extra} are not in it (run them from trl_nav.transforms)")
    check_params(stages, {k: v for k, v in params.items() if k not in ("lidar_tracker", "noisy_tracker")})
    sfm_params, app_params = dict(params.get("sfm_delta", {})), dict(params.get("app", {}))
    bad = sorted(set(sfm_params) - set(_OBSTACLE_KEYS)) + sorted(f"app.{k}" for k in set(app_params) - {"max_noise_m"})
    if bad:
        raise ValueError(f"options {bad} are not in the exported pipeline (it takes sfm_delta's obstacle_* and "
                         "app.max_noise_m; the force constants are the paper's)")
    monitor = dict(params.get("collision_monitor", {}))
    geometry = sorted(set(monitor) & {"robot_radius", "range_max", "num_beams", "fov_deg"})
    if geometry:
        raise ValueError(f"collision_monitor options {geometry} come from the checkpoint's env in the pipeline")
    try:
        CollisionMonitor(**monitor)  # its own options and checks
    except TypeError as err:
        raise ValueError(f"collision_monitor: {err}") from None
    return {"app": "app" in stages, "sfm": "sfm_delta" in stages,
            "obstacle": {_OBSTACLE_KEYS[k]: v for k, v in sfm_params.items()} or None,
            "app_max_noise_m": float(app_params.get("max_noise_m", 0.0)),
            "monitor": monitor if "collision_monitor" in stages else None}


def export_pipeline(checkpoint: str | Path, out: str | Path, app: bool = True, sfm: bool = True,
                    obstacle: dict | None = None, app_max_noise_m: float = 0.0,
                    monitor: dict | None = None) -> tuple[Path, Path]:
    """Write the scripted :class:`PlannerPipeline` of ``checkpoint`` (TorchScript) plus its JSON sidecar;
    ``obstacle``: the hybrid model's static-obstacle term (keys of :func:`obstacle_force`; default off);
    ``app_max_noise_m``: APP's noise gate (0: off); ``monitor``: the collision monitor's options (None: no monitor).
    :func:`pipeline_options` turns an evaluated model into these."""
    from trl_nav.envs.scenarios import scenario_config
    from trl_nav.train.policy import load_actor

    actor_mod, cfg, _ = load_actor(checkpoint)
    if cfg.env.history != 1:
        raise ValueError("the pipeline export takes single scans (θ_n = 1); the checkpoint has "
                         f"θ_n = {cfg.env.history}")
    env_cfg, _ = scenario_config(cfg.env.scenario, **cfg.env.overrides)
    model = PlannerPipeline(actor_mod.module, app=app, sfm=sfm, range_max=env_cfg.range_max,
                            num_beams=env_cfg.num_beams, fov_deg=env_cfg.fov_deg, dt=env_cfg.dt,
                            low=(env_cfg.v_min, -env_cfg.w_max), high=(env_cfg.v_max, env_cfg.w_max),
                            obstacle={"robot_radius": env_cfg.robot_radius, **(obstacle or {})},
                            app_max_noise_m=app_max_noise_m, monitor=monitor)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    torch.jit.save(torch.jit.script(model), str(tmp))
    tmp.replace(out)
    meta = {**sidecar(cfg, env_cfg), "format": "torchscript-pipeline", "stages": (["app"] if app else []) +
            ["actor"] + (["sfm_delta"] if sfm else []) + (["collision_monitor"] if monitor is not None else []),
            "obstacle": obstacle or {}, "app_max_noise_m": app_max_noise_m, "monitor": monitor,
            "inputs": ["scan (B, beams) [m]", "goal (B, 2) [m, rad]", "rel_pos (B, K, 2) [m] robot frame",
                       "rel_vel (B, K, 2) [m/s] agent minus robot velocity", "mask (B, K) bool",
                       "robot_vel (B, 2) last executed (v, omega)"], "checkpoint": str(checkpoint)}
    side = atomic_write_text(str(out) + ".json", json.dumps(meta, indent=1))
    return out, side
