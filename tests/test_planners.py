"""The DWA baseline (issue 14): reaches goals, stops before an unmapped wall, respects its limits, refuses
impossible configurations, and runs as a model of the harness (with APP's circles in its costmap)."""

import json

import pytest
import torch
import yaml

from trl_nav.envs.episodes import run_first_episodes
from trl_nav.envs.scenarios import make_env
from trl_nav.eval.harness import Harness, load_recipe
from trl_nav.planners import DWAConfig, DWAPlanner, inflation_cost
from trl_nav.planners import dwa as dwa_module
from trl_nav.typed_config import ConfigError


def test_dwa_reaches_goals_on_the_empty_map():
    env = make_env("empty", batch_size=12, seed=3)
    res = run_first_episodes(env, DWAPlanner(env))
    assert res.rates()["SR"] >= 90
    # It drives the global path, not a detour.
    assert float(res.path_length[res.outcome == 0].mean()) < 1.2 * float(
        torch.linalg.vector_norm(res.goal - res.start, dim=-1)[res.outcome == 0].mean())


def test_dwa_stops_before_a_wall_its_map_does_not_have(tmp_path):
    wall = {"type": "FeatureCollection", "name": "blocked", "bbox": [0, 0, 20, 20],
            "features": [{"type": "Feature", "properties": {},
                          "geometry": {"type": "Polygon",
                                       "coordinates": [[[9, 0], [9.3, 0], [9.3, 20], [9, 20], [9, 0]]]}}]}
    path = tmp_path / "blocked.geojson"
    path.write_text(json.dumps(wall))
    kw = dict(batch_size=4, seed=0, lidar_noise_std=0.0, fixed_start=(5.0, 10.0, 0.0), fixed_goal=(15.0, 10.0))
    planned_on = make_env("empty", **kw)  # the planner's map: no wall, the global path runs straight through
    env = make_env("empty", map=str(path), **kw)
    dwa = DWAPlanner(planned_on)
    td = env.reset()
    speeds = []
    for _ in range(60):
        td = dwa(td)
        td = env.step(td)
        assert not bool(td["next", "events", "collision_wall"].any())
        td = td["next"]
        speeds.append(td["robot_vel"][:, 0].clone())
    x = td["truth", "robot_pose"][:, 0]
    assert bool((x < 9.0 - 0.3).all()) and bool((x > 7.0).all())  # drove up to the wall, not through it
    assert float(torch.stack(speeds[-10:]).abs().max()) < 0.11  # and stands (or creeps) in front of it


def test_dwa_respects_its_acceleration_limits():
    env = make_env("train", batch_size=8, seed=1, lidar_noise_std=0.0)
    cfg = DWAConfig(acc_lim_x=0.5, acc_lim_theta=1.0)
    dwa = DWAPlanner(env, cfg)
    td = env.reset()
    prev = td["robot_vel"].clone()
    dt = env.base_env.cfg.dt
    for _ in range(40):
        td = dwa(td)
        a = td["action"]
        assert bool(((a[:, 0] - prev[:, 0]).abs() <= 0.5 * dt + 1e-5).all())
        assert bool(((a[:, 1] - prev[:, 1]).abs() <= 1.0 * dt + 1e-5).all())
        assert bool((a[:, 0] >= 0).all()) and bool((a[:, 0] <= env.base_env.cfg.v_max + 1e-6).all())
        td = env.step(td)["next"]
        prev = td["robot_vel"].clone()


def test_a_robots_commands_do_not_depend_on_the_robots_batched_with_it():
    # A batch of 8 against one planner per robot fed the same observations: the same commands (every robot's
    # trajectories have the point count of v_max; with the count of its block's fastest robot, 1 of these 480
    # commands differed by 0.06).
    env = make_env("train", batch_size=8, seed=2, lidar_noise_std=0.0)
    batched = DWAPlanner(env)
    alone = [DWAPlanner(make_env("train", batch_size=1, seed=0)) for _ in range(8)]
    td = env.reset()
    for _ in range(60):
        td = batched(td)
        for i, planner in enumerate(alone):
            torch.testing.assert_close(planner(td[i:i + 1].clone())["action"][0], td["action"][i],
                                       rtol=0, atol=1e-6)
        td = env.step(td)["next"]


def test_impossible_configurations_are_named():
    env = make_env("empty", batch_size=1)
    with pytest.raises(ConfigError, match="acc_lim_x"):
        DWAConfig(acc_lim_x=0.0)
    with pytest.raises(ValueError, match="finer than the map"):
        DWAPlanner(env, {"costmap_resolution": 0.05})  # the built-in plans are rasterised at 0.1 m
    with pytest.raises(ValueError, match="window is empty"):
        DWAPlanner(env, {"min_vel_x": 0.8, "max_vel_x": 0.5})
    assert inflation_cost(torch.tensor([0.4]), 0.3, 0.55, 10.0).item() == 92.0  # floor(252 e^-1)


def test_dwa_and_dwa_app_run_as_harness_models(tmp_path, monkeypatch):
    recipe = {"name": "dwa", "episodes": 4, "seed": 5, "trackers": ["gt"],
              "scenarios": {"PE 1 m/s": {"scenario": "encounter_perpendicular"}},
              "models": {"DWA": {"strategy": "dwa"}, "DWA+APP": {"strategy": "dwa_app"}}}
    path = tmp_path / "r.yaml"
    path.write_text(yaml.safe_dump(recipe))
    results = Harness(load_recipe(path), tmp_path / "out").run()
    cells = results["cells"]
    assert set(cells) == {"PE 1 m/s/DWA/gt", "PE 1 m/s/DWA+APP/gt"}
    for c in cells.values():
        assert c["policy"]["file"].startswith("dwa") and c["episodes"] == 4
    # The circles change what DWA does (its costmap holds them): not the same episode outcomes and paths.
    assert cells["PE 1 m/s/DWA/gt"]["path_m"] != cells["PE 1 m/s/DWA+APP/gt"]["path_m"]
    # A model added to the recipe: the stored cells are kept (a scenario name may hold '/'), only the new one runs.
    recipe["models"]["DWA 5 samples"] = {"strategy": "dwa", "params": {"dwa": {"vx_samples": 5}}}
    path.write_text(yaml.safe_dump(recipe))
    again = Harness(load_recipe(path), tmp_path / "out").run()["cells"]
    assert set(again) == {"PE 1 m/s/DWA/gt", "PE 1 m/s/DWA+APP/gt", "PE 1 m/s/DWA 5 samples/gt"}
    assert again["PE 1 m/s/DWA/gt"]["wall_s"] == cells["PE 1 m/s/DWA/gt"]["wall_s"]
    assert again["PE 1 m/s/DWA 5 samples/gt"]["policy"]["sha256"] != cells["PE 1 m/s/DWA/gt"]["policy"]["sha256"]
    recipe["models"].pop("DWA 5 samples")
    # A new planner version (its commands changed): its stored cells are recomputed.
    monkeypatch.setattr(dwa_module, "PLANNER_VERSION", "dwa-test")
    path.write_text(yaml.safe_dump(recipe))
    fresh = Harness(load_recipe(path), tmp_path / "out").run()["cells"]
    assert fresh["PE 1 m/s/DWA/gt"]["policy"]["sha256"] != cells["PE 1 m/s/DWA/gt"]["policy"]["sha256"]
    for bad, match in (({"strategy": "dwa", "checkpoint": "checkpoints/op_ddpg.pt"}, "no checkpoint"),
                       ({"strategy": "dwa", "params": {"dwa": {"acc_lim_x": -1}}}, "acc_lim_x"),
                       ({"strategy": "dwa", "params": {"at": {}}}, "params")):
        recipe["models"] = {"X": bad}
        path.write_text(yaml.safe_dump(recipe))
        with pytest.raises(ConfigError, match=match):
            load_recipe(path)


def test_the_host_path_descent_is_the_torch_descent_bit_for_bit(monkeypatch):
    """The global path's steepest descent runs in numpy on the CPU (per-point loop): the same points, bit for
    bit, as the torch loop it replaces there (which stays for other devices), from robots' starts and a row
    that starts on its goal."""
    import math

    from trl_nav.sim.geometry import unit_vector

    env = make_env("train", batch_size=9, seed=4)
    td = env.reset()
    planner = DWAPlanner(env)
    rows = torch.arange(9)
    start, goal = td["truth", "robot_pose"][:, :2].clone(), td["truth", "goal_pos"]
    start[8] = goal[8]
    planner.potential.set_goals(rows, goal)
    dirs = unit_vector(torch.arange(16) * (2 * math.pi / 16)) * 0.1
    res = planner.world.raster_res_m
    sub = torch.tensor([2, 5, 8])
    for r in (rows, sub):
        ref = dwa_module._descend(planner.potential.fields[r], planner.potential.origins[r], start[r], goal[r],
                                  dirs, res, 0.1, 400)
        host = dwa_module._descend_numpy(planner.potential.fields.numpy(), planner.potential.origins.numpy(),
                                         r.numpy(), start[r].numpy(), goal[r].numpy(), dirs.numpy(), res, 0.1, 400)
        assert torch.equal(ref, torch.from_numpy(host))
        assert torch.equal(ref[:, -1], goal[r])  # every path reached its goal within 40 m
        assert (ref[:, 1:] - ref[:, :-1]).norm(dim=-1).max() <= 0.1 + 1e-5
    # plan() takes the host descent where the host may read, the torch loop on an accelerator's path: one path.
    from trl_nav.sim.device import no_host_syncs

    used = []
    for name in ("_descend", "_descend_numpy"):
        real = getattr(dwa_module, name)
        monkeypatch.setattr(dwa_module, name, lambda *a, _r=real, _n=name: used.append(_n) or _r(*a))
    planner.plan(sub, start[sub], goal[sub], new_goal=False)
    host_path = planner.path[sub].clone()
    with no_host_syncs():
        planner.plan(sub, start[sub], goal[sub], new_goal=False)
    assert used == ["_descend_numpy", "_descend"] and torch.equal(planner.path[sub], host_path)
