"""trl_nav: TorchRL lidar navigation among pedestrians (Gil & Sanfeliu reproduction).

``trl_nav.make_env`` and ``trl_nav.NavEnvConfig`` load lazily, so robot-side modules
(``trl_nav.robot``, ``trl_nav.sim``) import without TorchRL. Importing ``trl_nav`` registers
``gymnasium.make("trl_nav/Nav-v0")`` with string entry points (nothing heavy is imported until an
env is made); without gymnasium installed (e.g. on a robot) the registration is skipped.
"""

from typing import Any

__version__ = "0.1.0"

__all__ = ["ENV_VERSION", "NavEnvConfig", "make_env"]

_gym: Any
try:
    import gymnasium as _gym
except ImportError:  # robot-side installs need only torch
    _gym = None
if _gym is not None and "trl_nav/Nav-v0" not in _gym.registry:
    _gym.register(id="trl_nav/Nav-v0", entry_point="trl_nav.envs.gym:NavGymEnv",
                  vector_entry_point="trl_nav.envs.gym:NavVectorEnv")


def __getattr__(name: str):
    if name in ("ENV_VERSION", "NavEnvConfig"):
        from trl_nav.envs import config

        return getattr(config, name)
    if name == "make_env":
        from trl_nav.envs.scenarios import make_env

        return make_env
    raise AttributeError(f"module 'trl_nav' has no attribute {name!r}")
