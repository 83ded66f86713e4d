"""Pooled resets (``NavEnvConfig.episode_pool``, issue 16): episodes drawn once on the device, indexed by every
reset, merged with ``torch.where`` so that a reset makes no host read. On CPU the pool is off by default (every
table is measured with a fresh draw per reset); these tests turn it on."""

from pathlib import Path

import pytest
import torch
from tensordict import TensorDict

from trl_nav import make_env
from trl_nav.envs.config import NavEnvConfig
from trl_nav.envs.nav_env import NavEnv
from trl_nav.sim.geodesic import GeodesicDistance
from trl_nav.sim.sampling import SamplingError

ZARA1 = str(Path(__file__).parent / "data" / "trajectories" / "zara1.txt")
GEODESIC = {"distg_mode": "geodesic", "path_inflation_m": 0.8, "path_inflation_cost": 3.0}


def _state(env: NavEnv) -> dict:
    out = {k: getattr(env, k).clone() for k in ("pose", "goal_pos", "vel", "steps", "goal_dist", "ranges", "v_cap")}
    out.update({f"crowd.{k}": getattr(env.crowd, k).clone() for k in env.crowd.STATE})
    return out


def _partial(env: NavEnv, mask: torch.Tensor):
    return env._reset(TensorDict({"_reset": mask[:, None]}, batch_size=env.batch_size))


def _act(env: NavEnv, gen: torch.Generator) -> None:
    b = env.batch_size[0]
    action = torch.rand(b, 2, generator=gen) * torch.tensor([0.5, 2.0]) - torch.tensor([0.0, 1.0])
    env.step(TensorDict({"action": action}, batch_size=[b]))


@pytest.mark.parametrize("kw", [{"map": "building2", "num_agents": 12, "agent_model": "sfm"},
                                {"map": "empty", "num_agents": 6, "agent_model": "cvm"},
                                {"map": "train", "v_max_scale_range": (0.6, 1.0), "reward": GEODESIC}])
def test_a_pooled_partial_reset_touches_only_its_rows_and_gives_them_pool_episodes(kw):
    env = NavEnv(NavEnvConfig(episode_pool=32, **kw), batch_size=6, seed=3)
    env.reset()
    gen = torch.Generator().manual_seed(0)
    for _ in range(4):
        _act(env, gen)
    before = _state(env)
    mask = torch.tensor([True, False, False, True, True, False])
    out = _partial(env, mask)
    after = _state(env)
    keep = ~mask
    for k in before:
        assert torch.equal(after[k][keep], before[k][keep]), k
    assert not torch.equal(after["pose"][mask], before["pose"][mask])
    assert (after["steps"][mask] == 0).all() and (after["vel"][mask] == 0).all()
    start, goal, heading = env._pool
    for r in mask.nonzero().squeeze(-1).tolist():  # every reset row holds one entry of the pool
        hit = (start == env.pose[r, :2]).all(-1) & (goal == env.goal_pos[r]).all(-1) & (heading == env.pose[r, 2])
        assert bool(hit.any()), r
    assert torch.equal(out["lidar"][mask], env.ranges[mask])
    if env.crowd.num_agents:  # reset rows start and end clear of the new crowd
        assert not bool(env.crowd.crowding(env.pose[:, :2], env.goal_pos)[mask].any())
    lo, hi = env.goals.dist_range
    d = torch.linalg.vector_norm(goal - start, dim=-1)
    assert bool(((d >= lo) & (d <= hi)).all())


def test_the_same_seed_gives_the_same_pooled_rollout_and_another_seed_another():
    def roll(seed):
        env = make_env("empty_ed_35", batch_size=4, seed=seed, num_agents=8, episode_pool=64, max_steps=15)
        torch.manual_seed(7)  # the random policy's draws
        return env.rollout(50, break_when_any_done=False)  # episodes end every 15 steps: partial resets

    a, b, c = roll(1), roll(1), roll(2)
    assert int(a["next", "done"].sum()) >= 8
    for key in ("lidar", "goal", ("truth", "agent_pos"), ("truth", "robot_pose"), ("next", "reward")):
        assert torch.equal(a[key], b[key]), key
    assert not torch.equal(a["truth", "robot_pose"], c["truth", "robot_pose"])
    env = make_env("empty_ed_35", batch_size=2, seed=1, episode_pool=64).base_env
    env.reset()
    assert env._pool is None  # a reset of every row draws afresh; the pool waits for the first partial reset
    _partial(env, torch.tensor([True, False]))
    pool = env._pool
    env.set_seed(1)
    env.reset()
    _partial(env, torch.tensor([True, False]))
    assert all(torch.equal(x, y) for x, y in zip(pool, env._pool))  # the pool is the seed's


def test_pooled_geodesic_distances_are_those_of_per_row_fields():
    env = make_env("mixed", batch_size=5, seed=0, reward=GEODESIC, episode_pool=24).base_env  # a pool of maps
    env.reset()
    gen = torch.Generator().manual_seed(1)
    for _ in range(3):
        _act(env, gen)
    mask = torch.tensor([True, False, True, True, False])
    _partial(env, mask)
    ref = GeodesicDistance(env.world, 5, env.geodesic.radius_m, inflation_m=0.8, inflation_cost=3.0)
    ref.set_goals(torch.arange(5), env.goal_pos)
    pts = env.pose[:, :2] + torch.tensor([0.3, -0.2])
    assert torch.equal(env.geodesic(pts), ref(pts))
    assert torch.equal(env.path_dist[mask], ref(env.pose[:, :2])[mask])
    env.reset()  # a reset of every row: fresh episodes, their own fields beside the pool's
    ref.set_goals(torch.arange(5), env.goal_pos)
    assert env.geodesic.n_pool == 24 and torch.equal(env.geodesic(pts), ref(pts))
    old = env.geodesic(pts)
    env.set_goal_distance_range(1.5, 3.0)
    _partial(env, torch.tensor([False, True, False, False, False]))  # a new pool: rows mid-episode keep theirs
    keep = torch.tensor([True, False, True, True, True])
    assert torch.equal(env.geodesic(pts)[keep], old[keep])


def test_a_new_goal_range_draws_a_new_pool_in_that_range():
    env = make_env("empty_ed_35", batch_size=3, seed=0, episode_pool=50).base_env
    env.reset()
    _partial(env, torch.tensor([True, True, False]))
    env.set_goal_distance_range(1.5, 3.0)
    _partial(env, torch.tensor([True, True, True]))
    start, goal, _ = env._pool
    d = torch.linalg.vector_norm(goal - start, dim=-1)
    assert start.shape == (50, 2) and bool(((d >= 1.5) & (d <= 3.0)).all())
    assert bool(((env.goal_dist >= 1.5) & (env.goal_dist <= 3.0)).all())


def test_rows_whose_new_crowd_crowds_them_draw_other_episodes():
    """A replayed crowd (one recording start per episode) crowds a quarter of first draws; the reset rows end
    with a start and goal clear of it, and nothing is left unresolved."""
    cfg = NavEnvConfig(map="empty", num_agents=30, agent_model="replay", replay_file=ZARA1, replay_offset=(3.0, 4.0),
                       agent_start_clearance=2.0, replay_start_candidates=1, episode_pool=64)
    env = NavEnv(cfg, batch_size=64, seed=0)
    env.reset()
    _partial(env, torch.zeros(64, dtype=torch.bool))  # draws the pool, resets nothing
    start, goal, _ = (t[:64] for t in env._pool)
    first = env.crowd.reset_where(torch.ones(64, dtype=torch.bool), start, goal, env.rng)
    assert float(first.float().mean()) > 0.1  # the case the redraws are for
    mask = torch.arange(64) % 2 == 0
    _partial(env, mask)
    assert not bool(env.crowd.crowding(env.pose[:, :2], env.goal_pos)[mask].any())
    assert int(env.unresolved_resets) == 0


def test_rows_no_pool_episode_clears_are_counted_and_check_resets_names_them():
    # A clearance wider than the map: every start or goal is crowded by some pedestrian.
    kw = dict(map="empty", num_agents=30, agent_model="sfm", agent_start_clearance=30.0)
    with pytest.raises(SamplingError, match="agent_start_clearance"):  # the per-reset draw raises at once
        NavEnv(NavEnvConfig(**kw), batch_size=2, seed=0).reset()
    env = NavEnv(NavEnvConfig(episode_pool=16, **kw), batch_size=2, seed=0)
    _partial(env, torch.ones(2, dtype=torch.bool))  # pooled: counted on the device, no host read in the reset
    assert int(env.unresolved_resets) == 2
    with pytest.raises(SamplingError, match=r"2 pooled reset\(s\).*agent_start_clearance"):
        env.check_resets()
    env = NavEnv(NavEnvConfig(episode_pool=16, map="empty", num_agents=30, agent_model="sfm"), batch_size=2, seed=0)
    _partial(env, torch.ones(2, dtype=torch.bool))
    env.check_resets()  # the usual clearance: nothing to report


def test_the_pool_size_defaults_to_off_on_cpu_and_is_checked():
    assert NavEnv(NavEnvConfig(), batch_size=1).pool_size == 0
    with pytest.raises(ValueError, match="episode_pool"):
        NavEnvConfig(episode_pool=-1)


@pytest.mark.parametrize("scenario, kw", [("train", {"history": 3}), ("building2_pd_20", {"num_agents": 4})])
def test_pooled_envs_pass_torchrl_spec_checks_and_roll_out_with_partial_resets(scenario, kw):
    from torchrl.envs.utils import check_env_specs

    env = make_env(scenario, batch_size=3, seed=0, episode_pool=16, max_steps=6, **kw)
    check_env_specs(env)
    td = env.rollout(20, break_when_any_done=False)  # an episode ends every 6 steps: partial resets
    assert int(td["next", "done"].sum()) >= 6 and env.base_env._pool is not None
    assert bool(torch.isfinite(td["lidar"]).all())
