"""trl_nav: TorchRL lidar navigation among pedestrians (Gil & Sanfeliu reproduction)."""

__version__ = "0.1.0"

from trl_nav.envs.config import ENV_VERSION, NavEnvConfig  # noqa: E402
from trl_nav.envs.scenarios import make_env  # noqa: E402

__all__ = ["ENV_VERSION", "NavEnvConfig", "make_env"]

from trl_nav.envs import gym as _gym  # noqa: E402,F401  (registers trl_nav/Nav-v0)
