"""Gymnasium front-ends over the same batched world.

``gymnasium.make("trl_nav/Nav-v0", scenario="train")`` gives a single env (registered by ``import trl_nav``);
``gymnasium.make_vec("trl_nav/Nav-v0", num_envs=B, vectorization_mode="vector_entry_point")``
(or :class:`NavVectorEnv` directly) steps B robots in one batched :class:`NavEnv`, with
same-step autoreset (the final observation of a finished episode is in ``info["final_obs"]``).
Observations are dicts ``lidar`` (N,) [m], ``goal`` (2,) [m, rad], ``robot_vel`` (2,).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from trl_nav.envs.scenarios import make_env

OBS_KEYS = ("lidar", "goal", "robot_vel")


def _spaces(env) -> tuple[spaces.Dict, spaces.Box]:
    spec = env.observation_spec
    obs: dict[str, spaces.Space] = {}
    for k in OBS_KEYS:
        s = spec[k]
        low = s.space.low[0].cpu().numpy().astype(np.float32)
        high = s.space.high[0].cpu().numpy().astype(np.float32)
        obs[k] = spaces.Box(low, high, dtype=np.float32)
    a = env.action_spec.space
    act = spaces.Box(a.low[0].cpu().numpy().astype(np.float32), a.high[0].cpu().numpy().astype(np.float32),
                     dtype=np.float32)
    return spaces.Dict(obs), act


def _obs(td, row=None) -> dict:
    return {k: (td[k][row] if row is not None else td[k]).cpu().numpy().astype(np.float32) for k in OBS_KEYS}


class NavGymEnv(gym.Env):
    """One robot (B = 1) of :func:`make_env` behind the Gymnasium API."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(self, scenario: str = "train", render_mode: str | None = None, **overrides) -> None:
        self._env = make_env(scenario, batch_size=1, seed=0, **overrides)
        self.observation_space, self.action_space = _spaces(self._env)
        self.render_mode = render_mode
        self._td = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Gymnasium ``reset``: ``(observation, info)``."""
        super().reset(seed=seed)
        if seed is not None:
            self._env.set_seed(seed)
        self._td = self._env.reset()
        return _obs(self._td, 0), {}

    def step(self, action):
        """Gymnasium ``step``: ``(observation, reward, terminated, truncated, info)``."""
        td = self._td.clone(False)
        td["action"] = torch.as_tensor(np.asarray(action, dtype=np.float32)).reshape(1, 2)
        nxt = self._env.step(td)["next"]
        self._td = nxt
        info = {"reward_terms": {k: float(v[0]) for k, v in nxt["reward_terms"].items()},
                "events": {k: bool(v[0]) for k, v in nxt["events"].items()}}
        return (_obs(nxt, 0), float(nxt["reward"][0, 0]), bool(nxt["terminated"][0, 0]),
                bool(nxt["truncated"][0, 0]), info)

    def render(self):
        """An RGB array of the current state (``render_mode='rgb_array'``)."""
        from trl_nav.envs.render import draw_frame, draw_map, map_view

        base = self._env.base_env
        view = map_view(base.world, 480)
        img = draw_frame(draw_map(base.world, view), view, base.pose[0].cpu().numpy(),
                         base.goal_pos[0].cpu().numpy(), self._td["lidar"][0].cpu().numpy(),
                         base.beam_angles.cpu().numpy(), base.crowd.pos[0].cpu().numpy())
        return np.asarray(img)


class NavVectorEnv(VectorEnv):
    """B robots in one batched world behind ``gymnasium.vector.VectorEnv`` (same-step autoreset)."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 8, scenario: str = "train", **overrides) -> None:
        self.num_envs = num_envs
        self._env = make_env(scenario, batch_size=num_envs, seed=0, **overrides)
        self.single_observation_space, self.single_action_space = _spaces(self._env)
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, num_envs)
        self._td = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Gymnasium ``reset``: ``(observation, info)``."""
        if seed is not None:
            self._env.set_seed(int(np.asarray(seed).reshape(-1)[0]))
        self._td = self._env.reset()
        return _obs(self._td), {}

    def step(self, actions):
        """Gymnasium vector ``step`` (same-step autoreset): batched ``(obs, reward, terminated, truncated, info)``."""
        td = self._td.clone(False)
        td["action"] = torch.as_tensor(np.asarray(actions, dtype=np.float32)).reshape(self.num_envs, 2)
        td, root = self._env.step_and_maybe_reset(td)
        nxt = td["next"]
        done = nxt["done"].reshape(-1).cpu().numpy()
        info = {}
        if done.any():
            info["final_obs"] = _obs(nxt)
            info["_final_obs"] = done
        self._td = root
        return (_obs(root), nxt["reward"].reshape(-1).cpu().numpy().astype(np.float64),
                nxt["terminated"].reshape(-1).cpu().numpy(), nxt["truncated"].reshape(-1).cpu().numpy(), info)
