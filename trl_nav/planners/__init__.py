"""Classical planners that drive a :class:`~trl_nav.envs.nav_env.NavEnv` like a learned policy does."""

from trl_nav.planners.dwa import DWAConfig, DWAPlanner, inflation_cost

__all__ = ["DWAConfig", "DWAPlanner", "inflation_cost"]
