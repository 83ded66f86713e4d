"""The training distribution of issue 12: procedural floor plans, pools of maps (atlas), lidar artifacts,
the randomised speed limit and the smoothness price."""

import math

import numpy as np
import pytest
import torch

from trl_nav.envs.config import NavEnvConfig
from trl_nav.envs.nav_env import NavEnv
from trl_nav.envs.observation import LidarArtifacts
from trl_nav.envs.scenarios import SCENARIOS, make_env
from trl_nav.maps import MapFormatError, load_map, load_pool, procedural_names
from trl_nav.maps.atlas import build_atlas, tile_of
from trl_nav.maps.procedural import KINDS, generate_floor_plan
from trl_nav.sim.geodesic import GeodesicDistance
from trl_nav.sim.lidar import beam_angles, cast_rays, cast_rays_sorted
from trl_nav.sim.reward import RewardWeights, p2p_reward
from trl_nav.sim.sampling import FreeSpaceSampler, sample_start_goal_ed
from trl_nav.typed_config import ConfigError


@pytest.mark.parametrize("kind", KINDS)
def test_every_kind_is_seeded_and_hosts_ed_episodes(kind):
    a, b, c = generate_floor_plan(kind, 5), generate_floor_plan(kind, 5), generate_floor_plan(kind, 6)
    assert np.array_equal(a.free, b.free) and np.array_equal(a.segments, b.segments)
    assert not (a.free.shape == c.free.shape and np.array_equal(a.free, c.free))
    # Enclosed (the raster's border is a wall) and able to host the paper's 5-10 m ED episodes.
    assert not a.free[0].any() or a.segments[:, 0].min() == pytest.approx(0.0)
    sampler = FreeSpaceSampler(a, 0.5, 0.35)
    s, g = sample_start_goal_ed(sampler, 32, torch.Generator().manual_seed(0), (5.0, 10.0))
    d = torch.linalg.vector_norm(g - s, dim=-1)
    assert bool(((d >= 5.0) & (d <= 10.0)).all())


def test_speckle_and_ragged_walls_roughen_the_plan():
    smooth = generate_floor_plan("office", 2, size_m=(16.0, 12.0), ragged_p=0.0, speckle_per_m2=0.0)
    rough = generate_floor_plan("office", 2, size_m=(16.0, 12.0), ragged_p=0.3, speckle_per_m2=0.2)
    assert len(rough.segments) > 2 * len(smooth.segments)
    from scipy import ndimage

    # Speckle: blocked blobs of at most 3 x 3 cells (5-15 cm) that the smooth plan does not have.
    def specks(m):
        labels, n = ndimage.label(~m.free)
        sizes = np.bincount(labels.ravel())[1:]
        return int((sizes <= 9).sum())

    assert specks(rough) > specks(smooth) + 5


def test_bad_procedural_requests_are_named():
    with pytest.raises(ValueError, match="kind must be one of"):
        generate_floor_plan("castle", 0)
    with pytest.raises(ValueError, match="size_m"):
        generate_floor_plan("hall", 0, size_m=(2.0, 10.0))
    with pytest.raises(MapFormatError, match="procedural:KIND:SEED"):
        load_map("procedural:office:x")
    with pytest.raises(ValueError, match="procedural kinds"):
        procedural_names(2, kinds=("office", "castle"))
    with pytest.raises(ConfigError, match="procedural_kinds"):
        NavEnvConfig(procedural_maps=2, procedural_kinds=("castle",))
    with pytest.raises(ConfigError, match="v_max_scale_range"):
        NavEnvConfig(v_max_scale_range=(0.5, 1.5))
    with pytest.raises(ConfigError, match="lidar_short_p"):
        make_env("empty", lidar_short_p=2.0)


def _pool():
    return load_pool(("train", "procedural:clutter:3", "procedural:office:4"))


def test_atlas_lidar_and_geodesic_match_each_map_alone():
    atlas = _pool()
    worlds = [load_map(n) for n in ("train", "procedural:clutter:3", "procedural:office:4")]
    angles = beam_angles(64, 220.0)
    gen = torch.Generator().manual_seed(0)
    for tile, world in zip(atlas.tiles, worlds, strict=True):
        assert tile.name == world.name
        sampler = FreeSpaceSampler(world, 0.5, 0.35)
        xy, _ = sampler.draw((24,), gen)
        heading = (torch.rand(24, generator=gen) * 2 - 1) * math.pi
        off = torch.tensor(tile.offset, dtype=torch.float32)
        alone = cast_rays(xy, heading, angles, 5.0, world.segment_index(5.0).candidates(xy))
        pooled_index = atlas.segment_index(5.0)
        pooled = cast_rays(xy + off, heading, angles, 5.0, pooled_index.candidates(xy + off))
        assert torch.allclose(alone, pooled, atol=2e-4)
        # Each cell lists only its own tile's walls.
        ids = pooled_index.cells[pooled_index.cell_of(xy + off)]
        real = ids[ids < len(atlas.segments)]
        assert bool(((real >= tile.segment_slice[0]) & (real < tile.segment_slice[1])).all())
        assert bool((tile_of(atlas, xy + off) == atlas.tiles.index(tile)).all())
    # Geodesic distance to a goal: the same on the atlas as on the map alone (the rasters match where the
    # map's resolution is the atlas's).
    world, tile = worlds[0], atlas.tiles[0]
    sampler = FreeSpaceSampler(world, 0.5, 0.35)
    s, g = sample_start_goal_ed(sampler, 8, gen, (5.0, 10.0))
    off = torch.tensor(tile.offset, dtype=torch.float32)
    alone, pooled = GeodesicDistance(world, 8, 0.15), GeodesicDistance(atlas, 8, 0.15)
    rows = torch.arange(8)
    alone.set_goals(rows, g)
    pooled.set_goals(rows, g + off)
    assert torch.allclose(alone(s), pooled(s + off), atol=1e-4)


def test_pool_episodes_stay_on_one_map_and_use_every_map():
    atlas = _pool()
    sampler = FreeSpaceSampler(atlas, 0.5, 0.35)
    s, g = sample_start_goal_ed(sampler, 600, torch.Generator().manual_seed(1), (5.0, 10.0))
    ts, tg = tile_of(atlas, s), tile_of(atlas, g)
    assert bool((ts == tg).all()) and bool((ts >= 0).all())
    assert set(ts.tolist()) == {0, 1, 2}


def test_sorted_ray_casting_is_bit_identical_to_full_lists():
    atlas = _pool()
    index = atlas.segment_index(5.0)
    sampler = FreeSpaceSampler(atlas, 0.4, 0.35)
    gen = torch.Generator().manual_seed(3)
    xy, _ = sampler.draw((37,), gen)
    heading = torch.rand(37, generator=gen) * 6.28
    circles = torch.cat((xy[:, None] + torch.randn(37, 3, 2, generator=gen), torch.full((37, 3, 1), 0.3)), -1)
    angles = beam_angles(64, 220.0)
    full = cast_rays(xy, heading, angles, 5.0, index.candidates(xy), circles)
    assert index.trimmed_candidates(xy).shape[1] < index.cells.shape[1]
    for block in (1, 4, 64):
        assert torch.equal(cast_rays_sorted(xy, heading, angles, 5.0, index, circles, block=block), full)


def test_mixed_scenario_keeps_evaluation_maps_out():
    cfg = NavEnvConfig(**SCENARIOS["mixed"])
    names = cfg.map_names
    assert len(names) == 33 and names[0] == "train"
    for held_out in ("building1", "building2", "building3", "empty", "aws_bookstore", "nav2_depot"):
        assert not any(held_out in n for n in names)


def test_lidar_artifacts_rates_and_episode_noise():
    art = LidarArtifacts(max_range_p=0.1, short_p=0.05, extra_std_range=(0.0, 0.0), range_max=5.0)
    from tensordict import TensorDict

    td = TensorDict({"lidar": torch.full((200, 64), 2.0)}, batch_size=[200])
    out = art(td.clone())["lidar"]
    maxed = (out == 5.0).float().mean()
    short = (out < 2.0).float().mean()
    assert abs(float(maxed) - 0.1) < 0.01 and abs(float(short) - 0.05 * 0.9) < 0.01
    # Per-episode noise: one σ per robot, redrawn only for the rows that reset.
    env = make_env("empty", batch_size=6, seed=0, lidar_noise_std=0.0, lidar_extra_std_range=(0.05, 0.2))
    art = env.transform[1]
    env.reset()
    first = art.episode_std.clone()
    assert bool(((first >= 0.05) & (first <= 0.2)).all()) and first.unique().numel() == 6
    reset = torch.zeros(6, 1, dtype=torch.bool)
    reset[2] = True
    env.reset(TensorDict({"_reset": reset}, batch_size=[6]))
    changed = art.episode_std != first
    assert changed.tolist() == [False, False, True, False, False, False]
    # Off (the default): no transform is added, the env's draws are those of before.
    assert len(make_env("empty").transform) == 1


def test_speed_limit_is_drawn_per_episode_and_caps_the_executed_speed():
    cfg = NavEnvConfig(map="empty", v_max_scale_range=(0.5, 0.8))
    env = NavEnv(cfg, batch_size=32, seed=0)
    td = env.reset()
    cap = env.v_cap.clone()
    assert bool(((cap >= 0.5) & (cap <= 0.8)).all()) and cap.unique().numel() > 20
    td["action"] = torch.tensor([[1.0, 0.0]]).expand(32, 2).clone()
    out = env.step(td)["next"]
    assert torch.allclose(out["robot_vel"][:, 0], cap)
    # Off (the default): no draw from the env generator.
    a, b = NavEnv(NavEnvConfig(map="empty"), 4, seed=0), NavEnv(NavEnvConfig(map="empty"), 4, seed=0)
    a.reset()
    b.reset()
    assert torch.equal(a.rng.get_state(), b.rng.get_state()) and bool((a.v_cap == 1.0).all())


def test_smoothness_price_is_on_the_change_of_turn_rate():
    w = RewardWeights(smooth=0.5)
    z, f = torch.zeros(3), torch.zeros(3, dtype=torch.bool)
    omega, prev = torch.tensor([1.0, -1.0, 0.3]), torch.tensor([-1.0, -1.0, 0.1])
    t = p2p_reward(w, z + 5, z + 5, z + 1, omega, f, f, prev)
    assert torch.allclose(t["smooth"], torch.tensor([-1.0, 0.0, -0.1]))
    assert torch.equal(p2p_reward(RewardWeights(), z + 5, z + 5, z + 1, omega, f, f, prev)["smooth"], z)


def test_an_atlas_of_mismatched_resolutions_is_refused():
    odd = generate_floor_plan("open", 0, size_m=(8.0, 8.0), res_m=0.07)
    with pytest.raises(ValueError, match="integer ratio"):
        build_atlas([load_map("empty"), odd])


def test_crowd_stats_of_the_real_recording_and_of_our_crowd():
    from pathlib import Path

    from trl_nav.eval.crowd_stats import crowd_stats, simulate_crowd, wasserstein_1d
    from trl_nav.sim.replay import load_tracks

    tr = load_tracks(Path(__file__).parent / "data" / "trajectories" / "zara1.txt", fps=2.5, dt=0.4)
    real_stats = crowd_stats(tr.pos, tr.active, 0.4)
    real = real_stats.summary()
    # The numbers the data's SOURCES give (mean 1.07, median 1.15 m/s), and people keep ~1 m apart.
    assert real["speed_mean"] == pytest.approx(1.07, abs=0.01) and real["speed_median"] == pytest.approx(1.15, abs=0.01)
    assert 0.5 < real["nn_dist_median"] < 1.5 and real["agent_hours"] == pytest.approx(0.57, abs=0.01)
    # A simulated crowd (the calibration's set-up, short): speeds below the 1.2 m/s cap, the SFM constants
    # of the config reach the crowd (a larger σ keeps people farther apart: fewer close encounters).
    near = crowd_stats(*simulate_crowd({"sfm_sigma_ped": 0.3}, 300, 4, 12), 0.4)
    far = crowd_stats(*simulate_crowd({"sfm_sigma_ped": 0.6}, 300, 4, 12), 0.4)
    assert near.speeds.max() <= 1.2 + 1e-4
    assert far.encounters_per_agent_hour[0.6] < near.encounters_per_agent_hour[0.6]
    # Our crowd is measurably unlike the recording (no standing people, capped at 1.2 m/s): EMD of the speeds.
    assert wasserstein_1d(near.speeds, real_stats.speeds) > 0.1 > wasserstein_1d(near.speeds, far.speeds)
    with pytest.raises(ConfigError, match="sfm_tau"):
        NavEnvConfig(sfm_tau=0.0)


def test_the_one_recipe_builds_its_randomised_pool_env():
    from pathlib import Path

    from trl_nav.train.collection import build_env
    from trl_nav.train.config import TrainConfig
    from trl_nav.train.ddpg import build_models
    from trl_nav.typed_config import load_config

    root = Path(__file__).resolve().parents[1]
    cfg = load_config(TrainConfig, root / "recipes" / "train_ddpg.yaml", [])
    assert cfg.init_from is None and cfg.env.scenario == "mixed" and cfg.optim.n_steps == 10
    assert cfg.reward.distg_mode == "geodesic" and cfg.reward.smooth > 0 and cfg.env.curriculum
    env = build_env(cfg, batch_size=2)
    base = env.base_env
    assert len(base.world.tiles) == 33 and base.cfg.v_max_scale_range == (0.6, 1.0)
    assert any(isinstance(t, LidarArtifacts) for t in env.transform)
    td = env.rollout(3, break_when_any_done=False)
    assert td["next", "reward_terms", "smooth"].shape == (2, 3)
    actor, _ = build_models(cfg)  # sized from the recipe without an env
    assert actor(td[:, 0].clone())["action"].shape == (2, 2)
    ft = load_config(TrainConfig, root / "recipes" / "finetune_ddpg_mixed.yaml", [])
    assert ft.init_from and ft.env.overrides == cfg.env.overrides and ft.reward == cfg.reward


def test_env_scans_are_the_same_with_and_without_trimmed_blocks():
    pool = ("procedural:clutter:3", "procedural:office:4")
    envs = [NavEnv(NavEnvConfig(map="train", map_pool=pool, lidar_trim=t), batch_size=9, seed=4) for t in (True, False)]
    assert envs[0]._trim and not envs[1]._trim
    assert not NavEnv(NavEnvConfig(map="train"), batch_size=2)._trim  # short even lists: the padded path
    tds = [e.reset() for e in envs]
    assert torch.equal(tds[0]["lidar"], tds[1]["lidar"])
    gen = torch.Generator().manual_seed(0)
    for _ in range(5):
        a = torch.rand(9, 2, generator=gen) * torch.tensor([1.2, 2.0]) - torch.tensor([0.2, 1.0])
        outs = [e.step(td.set("action", a.clone()))["next"] for e, td in zip(envs, tds, strict=True)]
        assert torch.equal(outs[0]["lidar"], outs[1]["lidar"])
        tds = outs


def _crowd_env(lidar_trim=True, **kw):
    cfg = NavEnvConfig(map="train", map_pool=("procedural:clutter:3", "procedural:office:4"), num_agents=12,
                       agent_model="sfm", lidar_trim=lidar_trim, **kw)
    return NavEnv(cfg, batch_size=8, seed=6)


def test_pool_crowds_walk_on_the_robot_s_own_map():
    env = _crowd_env(agent_density_range=(3.0, 6.0))
    td = env.reset()
    crowd, world = env.crowd, env.world
    robot_tile = tile_of(world, env.pose[:, :2])
    assert bool(crowd.active.any())
    p0 = crowd.pos.clone()
    gen = torch.Generator().manual_seed(0)
    for _ in range(40):
        a = torch.rand(8, 2, generator=gen) * torch.tensor([0.2, 0.2])
        td = env.step(td.set("action", a))["next"]
        if bool(td["done"].any()):  # a fresh episode may start on another map: compare within the first ones
            break
    on = crowd.active
    assert bool((tile_of(world, crowd.pos)[on] == robot_tile[:, None].expand_as(on)[on]).all())
    # their waypoint targets lie on the same map, and they walk (SFM toward reachable targets)
    assert bool((tile_of(world, crowd.field.targets[crowd.target])[on] == robot_tile[:, None].expand_as(on)[on]).all())
    assert float(torch.linalg.vector_norm(crowd.pos - p0, dim=-1)[on].mean()) > 0.5


def test_crowd_density_sets_the_walking_share_of_the_slots():
    env = _crowd_env(agent_density_range=(4.0, 4.0))
    env.reset()
    area = env.crowd.spawner.component_area_m2(env.crowd.spawner.label_at(env.pose[:, :2]))
    want = (4.0 * area / 100).round().clamp_max(12)
    got = env.crowd.active.sum(-1)
    # the first `want` slots walk, less the few spawns that found no clear place
    assert bool((got <= want).all()) and bool((got >= want - 2).all()) and bool((want > 0).all())
    assert not bool(_crowd_env(agent_density_range=(0.0, 0.0)).crowd.active.any())
    with pytest.raises(ConfigError, match="agent_density_range"):
        NavEnvConfig(num_agents=3, agent_model="cvm", agent_density_range=(1.0, 2.0))
    with pytest.raises(ConfigError, match="agent_density_range"):
        NavEnvConfig(num_agents=3, agent_density_range=(2.0, 1.0))


def test_sorted_wall_distances_match_the_padded_lists():
    from trl_nav.sim.pedestrians import _nearest_wall, nearest_walls_sorted

    atlas = _pool()
    index = atlas.segment_index(1.5)
    xy, _ = FreeSpaceSampler(atlas, 0.4, 0.35).draw((6, 11), torch.Generator().manual_seed(2))
    d_full, c_full = _nearest_wall(xy, index.candidates(xy))
    mask = torch.rand(6, 11, generator=torch.Generator().manual_seed(3)) > 0.3
    for block in (1, 7, 64):
        d, c = nearest_walls_sorted(xy, index, block=block)
        assert torch.equal(d, d_full) and torch.equal(c, c_full)
        d, c = nearest_walls_sorted(xy, index, mask=mask, block=block)
        assert torch.equal(d[mask], d_full[mask]) and bool((d[~mask] == 1.0e6).all())
    # and the pedestrians of a pool walk the same with either path (env level)
    envs = [_crowd_env(lidar_trim=t, agent_density_range=(3.0, 8.0)) for t in (True, False)]
    assert envs[0].crowd._sorted_walls and not envs[1].crowd._sorted_walls
    tds = [e.reset() for e in envs]
    gen = torch.Generator().manual_seed(0)
    for _ in range(10):
        a = torch.rand(8, 2, generator=gen) * torch.tensor([1.0, 2.0]) - torch.tensor([0.0, 1.0])
        tds = [e.step(td.set("action", a.clone()))["next"] for e, td in zip(envs, tds, strict=True)]
        assert torch.equal(envs[0].crowd.pos, envs[1].crowd.pos)


def test_closest_passes_of_real_walkers_by_standing_people_and_of_a_moving_obstacle():
    """closest_passes: one value per pass (a walker within reach of something standing), the smallest centre
    distance; the real recording in tests/data has passes, none through a standing person; a walker that
    passes a standing point twice counts twice; shapes are checked."""
    from pathlib import Path

    from trl_nav.eval.crowd_stats import closest_passes
    from trl_nav.sim.replay import load_tracks

    tr = load_tracks(Path(__file__).parent / "data" / "trajectories" / "zara1.txt", fps=2.5, dt=0.4)
    d = closest_passes(tr.pos[None], tr.active[None], 0.4)
    assert d.size > 10 and (d > 0.3).all() and (d <= 3.0).all()
    t = torch.arange(21, dtype=torch.float64)
    x = torch.where(t <= 10, -2.0 + 0.4 * t, 2.0 - 0.4 * (t - 10))  # 1 m/s to x = 2 and back, through x = 0 twice
    walker = torch.stack((x, torch.full_like(x, 0.7)), -1)[None, :, None]  # (1, T, 1, 2), 0.7 m beside the line
    present = torch.ones(1, 21, 1, dtype=torch.bool)
    passes = closest_passes(walker, present, 0.4, obstacle=torch.zeros(1, 21, 2), reach=1.5)
    assert np.allclose(passes, [0.7, 0.7])  # out of reach at the turn: two passes
    assert closest_passes(walker, present, 0.4, obstacle=torch.zeros(1, 21, 2)).size == 1  # within 3 m throughout
    with pytest.raises(ValueError, match="obstacle"):
        closest_passes(walker, present, 0.4, obstacle=torch.zeros(21, 2))


def test_furnished_rooms_show_their_furniture_as_legs():
    from scipy import ndimage

    m = generate_floor_plan("furnished", 7, size_m=(16.0, 12.0))
    labels, _ = ndimage.label(~m.free)
    sizes = np.bincount(labels.ravel())[1:]
    legs = int(((sizes >= 1) & (sizes <= 4)).sum())  # 5-10 cm posts
    assert legs >= 40, legs  # tables and chairs: four legs each
    assert bool((sizes >= 20).any())  # and shelves
    # Pools named before the kind existed keep their maps: the default cycle is the first five kinds.
    assert "furnished" not in "".join(procedural_names(10))
    assert procedural_names(6, kinds=KINDS)[5] == "procedural:furnished:5"
