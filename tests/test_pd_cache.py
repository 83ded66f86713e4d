"""PD start/goal pairs cached on disk: a hit is bit-identical to planning, a damaged entry is planned again."""

import logging

import pytest
import torch

from trl_nav import make_env
from trl_nav.sim.goals import GoalSampler


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("TRL_NAV_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache" / "pd_pairs"


def _episodes(**kw):
    env = make_env("building1_pd", batch_size=4, seed=11, **kw)
    env.base_env.world._cache.pop("pd_pairs", None)  # no answer from this process's memory
    td = env.reset()
    return td["truth", "robot_pose"][:, :2].clone(), td["truth", "goal_pos"].clone(), env.base_env.rng.get_state()


def test_a_hit_is_bit_identical_to_planning(cache, monkeypatch):
    start, goal, state = _episodes()
    files = list(cache.glob("*.pt"))
    assert len(files) == 1

    def no_planning(*a, **k):
        raise AssertionError("planned although the answer is on disk")

    monkeypatch.setattr(GoalSampler, "_sample_pd", no_planning)
    s2, g2, st2 = _episodes()
    assert torch.equal(start, s2) and torch.equal(goal, g2) and torch.equal(state, st2)


def test_a_damaged_entry_is_planned_again_with_a_warning(cache, caplog):
    start, goal, state = _episodes()
    (f,) = cache.glob("*.pt")
    f.write_bytes(b"not a torch file")
    with caplog.at_level(logging.WARNING):
        s2, g2, st2 = _episodes()
    assert "planning again" in caplog.text
    assert torch.equal(start, s2) and torch.equal(goal, g2) and torch.equal(state, st2)
    assert torch.load(f, weights_only=True)["start"].shape == (4, 2)  # rewritten


def test_the_cache_can_be_turned_off(cache):
    _episodes(pd_cache=False)
    assert not cache.exists() or not list(cache.glob("*.pt"))


def test_the_key_follows_the_map_and_the_request(cache):
    _episodes()
    make_env("building2_pd", batch_size=4, seed=11).reset()
    make_env("building1_pd", batch_size=5, seed=11).reset()
    make_env("building1_pd", batch_size=4, seed=12).reset()
    assert len(list(cache.glob("*.pt"))) == 4
