"""global_path: the polar goal along the shortest free path (map-based; beyond the paper)."""

import math

import pytest
import torch
from torchrl.envs import Compose, TransformedEnv
from torchrl.envs.utils import check_env_specs

from trl_nav import make_env
from trl_nav.sim.lidar import cast_rays
from trl_nav.transforms.global_path import GlobalPathGoal
from trl_nav.transforms.strategy import validate_strategy, with_strategy


def _pair(scenario, seed=3, **kw):
    plain = make_env(scenario, batch_size=32, seed=seed, goal_noise_std=(0.0, 0.0))
    path = TransformedEnv(make_env(scenario, batch_size=32, seed=seed, goal_noise_std=(0.0, 0.0)),
                          Compose(GlobalPathGoal(**kw)))
    return plain.reset(), path.reset(), path


def test_in_open_space_it_points_at_the_goal():
    straight, along, _ = _pair("empty_ed_35")
    d0, b0 = straight["goal"].unbind(-1)
    d1, b1 = along["goal"].unbind(-1)
    # the path distance is the straight one up to the 8-neighbour grid's metric (at most 8 % longer)
    assert bool((d1 >= d0 - 0.2).all() and (d1 <= 1.09 * d0 + 0.2).all())
    assert float((torch.remainder(b1 - b0 + math.pi, 2 * math.pi) - math.pi).abs().max()) < math.pi / 32 + 1e-3


def test_behind_a_wall_it_points_along_a_clear_path():
    straight, along, env = _pair("building2_ed")
    nav = env.base_env
    xy, yaw = along["truth", "robot_pose"][:, :2], along["truth", "robot_pose"][:, 2]
    d0, b0 = straight["goal"].unbind(-1)
    segs = nav.far_index.candidates(xy)
    seen = cast_rays(xy, yaw + b0, torch.zeros(1), 5.0, segs)[:, 0]
    hidden = seen < torch.clamp(d0, max=5.0) - 0.05  # rows whose goal is behind a wall
    assert int(hidden.sum()) >= 5
    d1, b1 = along["goal"].unbind(-1)
    assert bool((d1[hidden] > d0[hidden] + 0.1).all())  # the path is longer than the straight line
    ahead = cast_rays(xy, yaw + b1, torch.zeros(1), 5.0, segs)[:, 0]
    assert bool((ahead[hidden] >= 1.5 - 1e-4).all())  # and its lookahead direction is free for 1.5 m


def test_it_is_a_first_stage_of_any_strategy_and_keeps_the_specs():
    assert validate_strategy(["global_path", "app", "sfm_delta", "at"])
    with pytest.raises(ValueError, match="comes first"):
        validate_strategy(["sfm_delta", "global_path"])
    env = with_strategy(make_env("building1_ed", batch_size=2, seed=0), "op_ddpg_path")
    check_env_specs(env, seed=0)
    with pytest.raises(ValueError, match="lookahead_m > 0"):
        GlobalPathGoal(lookahead_m=0)


def test_hold_keeps_the_lookahead_point_until_it_is_reached():
    from tensordict import TensorDict

    env = TransformedEnv(make_env("building2_ed", batch_size=8, seed=3, goal_noise_std=(0.0, 0.0)),
                         Compose(GlobalPathGoal(hold=True)))
    (t,) = [x for x in env.transform if isinstance(x, GlobalPathGoal)]
    td = env.reset()
    first = t.carrot.clone()
    assert bool(t.has_carrot.any())
    td = env.step(td.set("action", torch.zeros(8, 2)))["next"]  # standing: the point is not reached
    held = t.has_carrot.clone()
    assert torch.equal(t.carrot[held], first[held])
    env.reset(TensorDict({"_reset": torch.tensor([[True]] + [[False]] * 7)}, batch_size=[8]))
    assert torch.equal(t.carrot[1:][held[1:]], first[1:][held[1:]])  # the other rows keep theirs


def test_it_reuses_the_env_s_own_path_field_with_the_same_result():
    # Training with the geodesic progress reward: the env keeps the same field per row; the transform reads it
    # instead of planning again, and the goals it gives are the ones it computes on its own.
    reward = {"distg_mode": "geodesic", "path_inflation_m": 0.8, "path_inflation_cost": 3.0}
    envs = [TransformedEnv(make_env("building2_ed", batch_size=6, seed=5, goal_noise_std=(0.0, 0.0), **kw),
                           Compose(GlobalPathGoal())) for kw in ({"reward": reward}, {})]
    shared, own = ([x for x in e.transform if isinstance(x, GlobalPathGoal)][0] for e in envs)
    tds = [e.reset() for e in envs]
    assert shared.field is envs[0].base_env.geodesic and own.field is not envs[1].base_env.geodesic
    gen = torch.Generator().manual_seed(0)
    for _ in range(30):  # partial resets included: rows that arrive or collide start again
        a = torch.rand(6, 2, generator=gen) * 2 - 1
        tds = [e.step_and_maybe_reset(td.set("action", a.clone()))[1] for e, td in zip(envs, tds)]
        assert torch.equal(tds[0]["goal"], tds[1]["goal"])


def test_a_recipe_trains_with_the_path_goal_and_checks_its_options():
    from trl_nav.train.collection import policy_env, training_env
    from trl_nav.train.config import TrainConfig
    from trl_nav.typed_config import ConfigError, from_dict

    cfg = from_dict(TrainConfig, {"env": {"scenario": "train", "batch_size": 2, "global_path": {"lookahead_m": 2.0}}})
    for env in (training_env(cfg), policy_env(cfg, batch_size=3)):
        (t,) = [x for x in env.transform if isinstance(x, GlobalPathGoal)]
        assert t.lookahead_m == 2.0
    assert not [x for x in policy_env(from_dict(TrainConfig, {})).transform if isinstance(x, GlobalPathGoal)]
    with pytest.raises(ConfigError, match="env.global_path: .*lookahed"):
        from_dict(TrainConfig, {"env": {"global_path": {"lookahed": 2.0}}})
    with pytest.raises(ConfigError, match="env.history must be 1 with env.global_path"):
        from_dict(TrainConfig, {"env": {"history": 3, "global_path": {}}})


def test_the_harness_gives_a_path_trained_policy_its_options_and_warns_without_them(tmp_path, caplog):
    import logging

    import yaml

    from trl_nav.eval.harness import Harness, load_recipe
    from trl_nav.train.config import TrainConfig
    from trl_nav.train.ddpg import Trainer, export_policy
    from trl_nav.typed_config import from_dict

    cfg = from_dict(TrainConfig, {"env": {"scenario": "train", "batch_size": 2, "global_path": {"lookahead_m": 2.0}},
                                  "logger": {"dir": str(tmp_path / "run"), "tensorboard": False}})
    ckpt = export_policy(Trainer(cfg).state_dict(), tmp_path / "policy.pt")
    recipe = {"name": "p", "episodes": 2, "seed": 1, "trackers": ["gt"],
              "scenarios": {"b2": {"scenario": "building2_ed"}},
              "models": {"path": {"strategy": "op_ddpg_path", "checkpoint": str(ckpt)},
                         "plain": {"strategy": "op_ddpg", "checkpoint": str(ckpt)}}}
    (tmp_path / "r.yaml").write_text(yaml.safe_dump(recipe))
    h = Harness(load_recipe(tmp_path / "r.yaml"), tmp_path / "out")
    env, _ = h.env_for(h.recipe.scenarios["b2"], h.recipe.models["path"], "gt")
    (t,) = [x for x in env.transform if isinstance(x, GlobalPathGoal)]
    assert t.lookahead_m == 2.0  # the trained options, not the transform's defaults
    with caplog.at_level(logging.WARNING, logger="trl_nav.train.policy"):
        h.env_for(h.recipe.scenarios["b2"], h.recipe.models["plain"], "gt")
    assert "trained with env.global_path" in caplog.text


def test_on_its_own_scans_it_points_along_what_it_has_seen_and_reads_no_map(monkeypatch):
    # source="scan": no prior map. Behind a wall the scan shows, the lookahead direction is free; in open space
    # (nothing seen) the goal is straight ahead; neither planning nor visibility touches the map's tools.
    import trl_nav.transforms.global_path as gp

    def no_map(*a, **k):
        raise AssertionError("the scan path used the map")

    with monkeypatch.context() as m:
        for name in ("GeodesicDistance", "fat_ray_clear"):  # the map's planner and its wall visibility
            m.setattr(gp, name, no_map)
        straight, along, env = _pair("building2_ed", source="scan")
        (t,) = [x for x in env.transform if isinstance(x, GlobalPathGoal)]
        td = along
        for _ in range(6):  # stepping on replans from the scans only
            td = env.step(td.clone().set("action", torch.tensor([[0.3, 0.0]]).expand(32, 2).clone()))["next"]
        assert bool(torch.isfinite(td["goal"]).all())
    nav = env.base_env
    assert t.field is None and t.grid is not None  # no map field was planned
    xy, yaw = along["truth", "robot_pose"][:, :2], along["truth", "robot_pose"][:, 2]
    d0, b0 = straight["goal"].unbind(-1)
    segs = nav.far_index.candidates(xy)
    seen = cast_rays(xy, yaw + b0, torch.zeros(1), 5.0, segs)[:, 0]
    hidden = seen < torch.clamp(d0, max=5.0) - 0.3  # the scan shows a wall between robot and goal
    assert int(hidden.sum()) >= 5
    d1, b1 = along["goal"].unbind(-1)
    assert float((d1[hidden] > d0[hidden] + 0.1).float().mean()) >= 0.8  # what it saw of the wall is in the way
    ahead = cast_rays(xy, yaw + b1, torch.zeros(1), 5.0, segs)[:, 0]
    assert float((ahead[hidden] >= 1.5 - 1e-4).float().mean()) >= 0.9
    _, open_space, _ = _pair("empty", source="scan")  # no people either
    plain = make_env("empty", batch_size=32, seed=3, goal_noise_std=(0.0, 0.0)).reset()
    db = torch.remainder(open_space["goal"][:, 1] - plain["goal"][:, 1] + math.pi, 2 * math.pi) - math.pi
    # nothing in the way: straight at the goal (but where its line passes within the inflation of a wall it saw)
    assert int((db.abs() < 1e-4).sum()) >= 28


def test_a_scan_path_refuses_a_goal_beyond_its_window():
    with pytest.raises(ValueError, match="raise window_m"):
        _pair("building2_ed", source="scan", window_m=6.0)
    with pytest.raises(ValueError, match="source must be 'map'"):
        GlobalPathGoal(source="slam")


def test_a_model_s_path_options_update_the_trained_ones():
    from trl_nav.train.config import TrainConfig
    from trl_nav.train.policy import with_policy_strategy
    from trl_nav.typed_config import from_dict

    cfg = from_dict(TrainConfig, {"env": {"scenario": "train", "global_path": {"lookahead_m": 2.0}}})
    env = with_policy_strategy(make_env("building2_ed", batch_size=2, seed=0), "op_ddpg_path", None, cfg,
                               global_path={"source": "scan"})
    (t,) = [x for x in env.transform if isinstance(x, GlobalPathGoal)]
    assert (t.lookahead_m, t.source) == (2.0, "scan")  # trained lookahead kept, source from the model's params


def test_a_scan_path_replans_only_the_rows_an_evaluation_still_runs():
    from trl_nav.envs.episodes import LIVE_KEY

    ages = []
    for live in (True, False):
        env = TransformedEnv(make_env("building2_ed", batch_size=16, seed=3), Compose(GlobalPathGoal(source="scan")))
        (t,) = [x for x in env.transform if isinstance(x, GlobalPathGoal)]
        td = env.reset()
        for _ in range(12):  # driving on: new walls come into view
            td.set(LIVE_KEY, torch.full((16,), live))
            td = env.step(td.set("action", torch.tensor([[0.8, 0.3]]).expand(16, 2).clone()))["next"]
        ages.append(t._age.clone())
    assert bool((ages[0] < 12).any())  # running rows replanned
    assert bool((ages[1] == 12).all())  # finished rows never did (their goal still points somewhere finite)


def test_a_scan_path_is_the_same_on_the_same_seed():
    runs = []
    for _ in range(2):
        env = TransformedEnv(make_env("building2_ed", batch_size=8, seed=11), Compose(GlobalPathGoal(source="scan")))
        gen = torch.Generator().manual_seed(0)
        td, goals = env.reset(), []
        for _ in range(12):
            td = env.step_and_maybe_reset(td.set("action", torch.rand(8, 2, generator=gen) * 2 - 1))[1]
            goals.append(td["goal"].clone())
        runs.append(torch.stack(goals))
    assert torch.equal(runs[0], runs[1])
