"""Per-agent random streams: a crowd whose rows step apart, and an evaluation that skips its finished rows."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from trl_nav.envs.episodes import LIVE_KEY, run_first_episodes
from trl_nav.envs.scenarios import make_env
from trl_nav.sim.streams import stream_keys, stream_uniform


def test_stream_uniform_is_a_function_of_key_and_counter():
    key = stream_keys((4000,), torch.Generator().manual_seed(0))
    u = stream_uniform(key, torch.zeros_like(key), 8)
    assert u.shape == (4000, 8) and u.dtype == torch.float32
    assert bool(((u >= 0) & (u < 1)).all())
    assert torch.equal(u, stream_uniform(key.clone(), torch.zeros_like(key), 8))  # no hidden state
    second = stream_uniform(key, torch.ones_like(key), 8)  # the second block of 8 draws
    assert torch.equal(second, stream_uniform(key, torch.zeros_like(key), 16)[:, 8:])
    assert torch.equal(stream_uniform(key[7:9], torch.zeros(2, dtype=torch.long), 8), u[7:9])  # rows apart
    # Uniform and uncorrelated: draws of one stream, and neighbouring keys (k, k + 1).
    assert abs(float(u.mean()) - 0.5) < 0.01 and abs(float(u.std()) - 12 ** -0.5) < 0.01
    c = torch.corrcoef(u.T) - torch.eye(8)
    assert float(c.abs().max()) < 0.05
    near = stream_uniform(torch.arange(20000), torch.zeros(20000, dtype=torch.long), 1)[:, 0]
    assert abs(float(torch.corrcoef(torch.stack((near[:-1], near[1:])))[0, 1])) < 0.03
    assert np.histogram(near.numpy(), 10, (0, 1))[0].min() > 1800  # 2000 expected per bin
    with pytest.raises(TypeError, match="int64"):
        stream_uniform(key.float(), torch.zeros_like(key), 2)


def _roll(scenario: str, live_of, steps: int = 70, b: int = 12):
    env = make_env(scenario, batch_size=b, seed=3)
    base = env.base_env
    td = env.reset()
    gen = torch.Generator().manual_seed(5)
    out = []
    for i in range(steps):
        action = torch.rand(b, 2, generator=gen) * torch.tensor([0.3, 0.6]) - torch.tensor([0.0, 0.3])
        td = env.step(td.set("action", action).set(LIVE_KEY, live_of(i, b)))
        c = base.crowd
        out.append((c.pos.clone(), c.vel.clone(), c.target.clone(), c.redraws.clone(), base.ranges.clone(),
                    td["next", "lidar"].clone(), base.pose.clone()))
        td = td["next"].exclude("reward", "done", "terminated", "truncated")
    return out


@pytest.mark.parametrize("scenario", ["empty_ed_35", "building2_pd_20"])
def test_rows_stepped_apart_equal_the_whole_batch(scenario):
    """The crowd and lidar of rows marked live, stepped without the others, equal a whole-batch roll-out bit for bit;
    the other rows' pedestrians stand still. (With one generator for all rows this fails: the frozen rows' target
    redraws would shift the live rows' draws.)"""
    keep = torch.arange(12) % 3 != 0
    full = _roll(scenario, lambda i, b: torch.ones(b, dtype=torch.bool))
    part = _roll(scenario, lambda i, b: keep | (i < 10))
    for step, (f, p) in enumerate(zip(full, part)):
        assert all(torch.equal(x[keep], y[keep]) for x, y in zip(f, p)), f"step {step}"
    assert int(full[-1][3][keep].sum()) > 0  # live rows' pedestrians drew new targets
    assert int(full[-1][3][~keep].sum()) > int(part[-1][3][~keep].sum())  # frozen rows did not
    assert torch.equal(part[10][0][~keep], part[-1][0][~keep])  # and stood still


def test_social_force_crowd_draws_nothing_from_the_env_generator_while_stepping():
    env = make_env("empty_ed_50", batch_size=4, seed=1, lidar_noise_std=0.0)
    base = env.base_env
    env.reset()
    c = base.crowd
    for _ in range(60):
        state = base.rng.get_state()
        c.step(base.pose[:, :2], base.vel, base.pose[:, 2], base.rng)
        assert torch.equal(base.rng.get_state(), state)
    assert int(c.redraws.sum()) > 0


def test_first_episodes_equal_with_and_without_stepping_finished_rows(monkeypatch):
    """An evaluation steps only unfinished rows' crowd and lidar: every episode's outcome, length and path equal
    those of stepping all rows."""
    import trl_nav.envs.episodes as episodes

    class Straight(torch.nn.Module):  # drives ahead at 0.6 m/s, turning with the goal: episodes end at all times
        def forward(self, td):
            return td.set("action", torch.stack((torch.full_like(td["goal"][:, 1], 0.6),
                                                 td["goal"][:, 1].clamp(-0.5, 0.5)), -1))

    def run():
        env = make_env("empty_ed_35", batch_size=10, seed=4, max_steps=150)
        return run_first_episodes(env, Straight())

    skipping = run()
    monkeypatch.setattr(episodes, "LIVE_KEY", "not_read_by_the_env")  # every row steps
    stepping = run()
    assert len(set(skipping.steps.tolist())) > 3  # rows finished at different steps
    for name in ("outcome", "steps", "path_length", "min_agent_dist", "dw_sum"):
        assert torch.equal(getattr(skipping, name), getattr(stepping, name)), name


def test_pooled_partial_reset_keeps_the_other_rows_streams():
    env = make_env("empty_ed_35", batch_size=6, seed=2, episode_pool=32)
    base = env.base_env
    env.reset()
    for _ in range(30):
        base.crowd.step(base.pose[:, :2], base.vel, base.pose[:, 2], base.rng)
    before = (base.crowd.stream.clone(), base.crowd.redraws.clone())
    mask = torch.tensor([True, False, False, True, False, False])
    env.reset(TensorDict({"_reset": mask[:, None]}, batch_size=[6]))
    assert torch.equal(base.crowd.stream[~mask], before[0][~mask])
    assert torch.equal(base.crowd.redraws[~mask], before[1][~mask])
    assert not bool((base.crowd.stream[mask] == before[0][mask]).any())  # fresh streams
    assert int(base.crowd.redraws[mask].sum()) == 0


def test_dwa_plans_only_unfinished_rows():
    """NS-DWA skips an evaluation's finished rows (``episode_live`` False: command (0, 0), state kept); the running
    rows get the commands of planning every row, up to float rounding (vectorised sin / cos and the cost GEMM round
    a tensor's tail and a block's shape differently: not bit for bit, PLANNER_VERSION dwa-3)."""
    from trl_nav.planners import DWAPlanner

    env = make_env("building2_pd", batch_size=8, seed=11)
    every, some = DWAPlanner(env), DWAPlanner(env)
    td = env.reset()
    live = torch.ones(8, dtype=torch.bool)
    for step in range(40):
        if step == 5:
            live = torch.arange(8) % 2 == 1
            frozen = (some.memory[~live].clone(), some.blocked[~live].clone())
        full = every(td.clone())["action"]
        part = some(td.clone().set(LIVE_KEY, live))["action"]
        torch.testing.assert_close(part[live], full[live], rtol=0, atol=1e-4)
        assert bool((part[~live] == 0).all())
        assert torch.equal(some.blocked[live], every.blocked[live])
        td = env.step(td.set("action", full))["next"]
    assert torch.equal(some.memory[~live], frozen[0]) and torch.equal(some.blocked[~live], frozen[1])
    assert float(full[live, 0].abs().sum()) > 0  # the running rows drive
    # A scan that blocks every trajectory, until the recovery replans: only the running rows replan.
    paths, spun = some.path[~live].clone(), False
    for _ in range(every.cfg.recovery_after + 1):
        blocked_td = td.clone().set("lidar", torch.full_like(td["lidar"], 0.2))
        full = every(blocked_td.clone())["action"]
        part = some(blocked_td.clone().set(LIVE_KEY, live))["action"]
        torch.testing.assert_close(part[live], full[live], rtol=0, atol=1e-4)
        spun |= bool((full[:, 1] != 0).any())
    assert spun  # the rotate recovery ran
    assert torch.equal(some.path[~live], paths) and torch.equal(some.blocked[live], every.blocked[live])


def test_live_rows_is_the_index_of_a_proper_subset_else_none():
    from trl_nav.sim.device import live_rows, no_host_syncs

    assert live_rows(None) is None and live_rows(torch.ones(4, dtype=torch.bool)) is None
    assert torch.equal(live_rows(torch.tensor([[True], [False], [True]])), torch.tensor([0, 2]))
    assert live_rows(torch.zeros(3, dtype=torch.bool)).numel() == 0
    with no_host_syncs():  # an accelerator's path: every row, no host read
        assert live_rows(torch.tensor([True, False])) is None
