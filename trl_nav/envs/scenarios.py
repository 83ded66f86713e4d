"""Named scenarios: presets of the paper's experiment matrix (SPEC §7.4), and :func:`make_env`."""

from __future__ import annotations

import dataclasses
import math

import torch
from torchrl.envs import Compose, TransformedEnv

from trl_nav.envs.config import NavEnvConfig
from trl_nav.envs.nav_env import NavEnv
from trl_nav.envs.observation import LidarArtifacts, LidarNoise, observation_history
from trl_nav.maps import BUILTIN_MAPS
from trl_nav.typed_config import require

#: Extra (non-NavEnvConfig) options a scenario or override may set.
WRAPPER_OPTIONS = {"lidar_noise_std": 0.1, "history": 1, "lidar_max_range_p": 0.0, "lidar_short_p": 0.0,
                   "lidar_extra_std_range": (0.0, 0.0)}


def _scenarios() -> dict[str, dict]:
    s: dict[str, dict] = {}
    for name in BUILTIN_MAPS:  # every built-in map is a static ED scenario
        s[name] = {"map": name, "goal_mode": "ed", "num_agents": 0}
    for b in ("building1", "building2", "building3"):
        for g in ("ed", "pd"):
            s[f"{b}_{g}"] = {"map": b, "goal_mode": g, "num_agents": 0}  # Table 1 (E1)
        for n in (20, 100):
            s[f"{b}_pd_{n}"] = {"map": b, "goal_mode": "pd", "num_agents": n, "agent_model": "sfm"}  # Table 2 (E2)
    for n in (35, 50, 70):
        s[f"empty_ed_{n}"] = {"map": "empty", "goal_mode": "ed", "num_agents": n, "agent_model": "sfm"}  # E3
    s["empty_cvm_3"] = {"map": "empty", "goal_mode": "ed", "num_agents": 3, "agent_model": "cvm",
                        "agent_speed_range": (1.0, 6.0), "agent_max_speed": 6.0}  # E5-style crossings
    # E5 speed sweep: robot at the left of the empty map facing +x, goal 9 m ahead, forced crossings.
    s["empty_crossing"] = {"map": "empty", "goal_mode": "ed", "num_agents": 3, "agent_model": "crossing",
                           "fixed_start": (5.5, 10.0, 0.0), "fixed_goal": (14.5, 10.0)}
    # E6 encounters (Table 4): robot capped at 0.5 m/s, goal 6.5 m ahead, one person at 1 m/s (CVM: walks on
    # whatever the robot does, like a person who has not noticed it) crossing half-way, timed for a robot at
    # 0.5 m/s, with jitter (lateral ±0.3 m, timing ±0.5 s) over repetitions.
    # The `_sfm` variants: the same person as a social-force pedestrian who sees the robot and yields to it.
    for name, case in (("frontal", 12), ("perpendicular", 13)):
        s[f"encounter_{name}"] = {"map": "empty", "goal_mode": "ed", "num_agents": 3, "agent_model": "crossing",
                                  "crossing_cases": (case,), "crossing_speed": 1.0, "crossing_nominal_speed": 0.5,
                                  "v_max": 0.5, "fixed_start": (6.75, 10.0, 0.0), "fixed_goal": (13.25, 10.0)}
        s[f"encounter_{name}_sfm"] = {**s[f"encounter_{name}"], "crossing_model": "sfm", "agents_see_robot": True}
    # Training pool (issue 12): the training map, two real SLAM maps and 30 procedural floor plans as one
    # atlas, an episode on any of them; evaluation maps (the buildings, empty, aws_bookstore, nav2_depot)
    # stay out.
    s["mixed"] = {"map": "train", "map_pool": ("tb3_world", "aws_small_house"), "procedural_maps": 30,
                  "procedural_seed": 1000, "goal_mode": "ed", "num_agents": 0}
    return s


SCENARIOS = _scenarios()
CONFIG_FIELDS = tuple(f.name for f in dataclasses.fields(NavEnvConfig))


def scenario_config(scenario: str, **overrides) -> tuple[NavEnvConfig, dict]:
    """Resolve a scenario plus overrides into a :class:`NavEnvConfig` and the wrapper options."""
    if scenario not in SCENARIOS:
        raise ValueError(f"unknown scenario {scenario!r}; valid scenarios: {', '.join(sorted(SCENARIOS))}")
    valid = set(CONFIG_FIELDS) | set(WRAPPER_OPTIONS)
    unknown = sorted(set(overrides) - valid)
    if unknown:
        raise ValueError(f"unknown override(s) {', '.join(unknown)}; valid overrides: {', '.join(sorted(valid))}")
    merged = {**WRAPPER_OPTIONS, **SCENARIOS[scenario], **overrides}
    wrapper = {k: merged.pop(k) for k in WRAPPER_OPTIONS}
    h, sigma = wrapper["history"], wrapper["lidar_noise_std"]
    require(isinstance(h, int) and not isinstance(h, bool) and h >= 1, "history", "an integer >= 1 (θ_n)", h)
    require(isinstance(sigma, (int, float)) and not isinstance(sigma, bool) and math.isfinite(sigma) and sigma >= 0,
            "lidar_noise_std", "a finite number >= 0 [m]", sigma)
    for key in ("lidar_max_range_p", "lidar_short_p"):
        p = wrapper[key]
        require(isinstance(p, (int, float)) and not isinstance(p, bool) and 0 <= p <= 1, key,
                "a probability in [0, 1]", p)
    ex = wrapper["lidar_extra_std_range"]
    require(isinstance(ex, (list, tuple)) and len(ex) == 2 and all(isinstance(v, (int, float)) for v in ex)
            and 0 <= ex[0] <= ex[1] and math.isfinite(ex[1]), "lidar_extra_std_range",
            "(low, high) with 0 <= low <= high [m]", ex)
    wrapper["lidar_extra_std_range"] = tuple(float(v) for v in ex)
    return NavEnvConfig(**merged), wrapper


def make_env(scenario: str = "train", batch_size: int = 1, seed: int | None = 0,
             device: torch.device | str = "cpu", **overrides) -> TransformedEnv:
    """A ready-to-use env: :class:`NavEnv` + lidar noise (σ, default 0.1 m) + θ_n history.

    Args:
        scenario: a name of :data:`SCENARIOS` (every built-in map name is one).
        batch_size: number of robots B.
        seed: env seed.
        device: torch device.
        **overrides: any :class:`NavEnvConfig` field (``map``, ``num_agents``, ``agent_model``,
            ``goal_mode``...) and ``lidar_noise_std`` [m], ``history`` (θ_n).

    Example:
        >>> env = make_env("empty", batch_size=2, lidar_noise_std=0.0)
        >>> env.reset()["lidar"].shape
        torch.Size([2, 64])
    """
    cfg, wrapper = scenario_config(scenario, **overrides)
    base = NavEnv(cfg, batch_size=batch_size, device=device, seed=seed)
    noise = LidarNoise(wrapper["lidar_noise_std"], cfg.range_max)
    noise.env_rng = base.rng  # the env seed fixes the noise draws, whatever wraps the env later
    transforms = [noise]
    if wrapper["lidar_max_range_p"] > 0 or wrapper["lidar_short_p"] > 0 or wrapper["lidar_extra_std_range"][1] > 0:
        art = LidarArtifacts(wrapper["lidar_max_range_p"], wrapper["lidar_short_p"],
                             wrapper["lidar_extra_std_range"], cfg.range_max)
        art.env_rng = base.rng
        transforms.append(art)
    if wrapper["history"] > 1:
        transforms.append(observation_history(int(wrapper["history"])))
    return TransformedEnv(base, Compose(*transforms))
