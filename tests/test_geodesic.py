"""Path distance fields (sim.geodesic) and the ``geodesic`` progress reward of NavEnv."""

import json
import math

import numpy as np
import pytest
import torch
from shapely.geometry import box, mapping

from trl_nav.maps.polygon import world_map_from_polygons
from trl_nav.sim.geodesic import GeodesicDistance, distances_from, lookup

# 10 x 10 m room, a wall x in [4.9, 5.1] from y = 0 to 8: the only way across is the gap y in [8, 10].
WALL = box(4.9, 0.0, 5.1, 8.0)


def _gap_world():
    return world_map_from_polygons("gap", (0.0, 0.0, 10.0, 10.0), [WALL])


def test_fields_follow_the_free_space_and_interpolate():
    world = _gap_world()
    geo = GeodesicDistance(world, 3, radius_m=0.15)
    geo.set_goals(torch.tensor([0, 1, 2]), torch.tensor([[2.0, 7.0], [8.0, 2.0], [8.0, 2.0]]))
    pts = torch.tensor([[2.0, 2.0], [2.0, 2.0], [5.0, 4.0]])  # the last one is inside the wall
    d = geo(pts)
    # Same side: straight within the 8-connected metric's 8 %.
    assert 5.0 - 0.1 < float(d[0]) < 5.0 * 1.09
    # Across the wall: around its inflated end (4.75..5.25, 8.15) and back down.
    lb = math.hypot(2.75, 6.15) + math.hypot(2.75, 6.15) + 0.5
    assert lb - 0.1 < float(d[1]) < 1.09 * lb
    assert math.isinf(float(d[2]))
    # At the goal the distance is under a cell diagonal; interpolation is continuous between cells.
    at_goal = geo(torch.tensor([[2.0, 7.0], [8.0, 2.0], [8.0, 2.0]]))
    assert float(at_goal[:2].max()) < 0.15
    xs = torch.linspace(1.0, 3.0, 41)
    line = torch.stack((xs, torch.full_like(xs, 2.0)), -1)
    fields = geo.fields[:1].expand(41, -1, -1)
    vals = lookup(fields, line, world.raster_origin, world.raster_res_m)
    assert float(vals.diff().abs().max()) < 0.05 * 1.5  # 5 cm steps move the value by at most ~5 cm


def test_distances_from_snaps_a_source_in_the_margin_and_rejects_an_empty_raster():
    world = _gap_world()
    f = distances_from(world, np.array([[4.8, 2.0]]), radius_m=0.3)  # 0.1 m from the wall: below 0.3
    assert np.isfinite(f).any() and f.min() == 0.0
    with pytest.raises(ValueError, match="clearance"):
        distances_from(world, np.array([[2.0, 2.0]]), radius_m=50.0)


def _env(tmp_path, mode):
    from trl_nav.envs.config import NavEnvConfig
    from trl_nav.envs.nav_env import NavEnv
    from trl_nav.sim.reward import RewardWeights

    path = tmp_path / "gap.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "name": "gap", "bbox": [0, 0, 10, 10],
                                "features": [{"type": "Feature", "properties": {},
                                              "geometry": mapping(WALL)}]}))
    cfg = NavEnvConfig(map=str(path), fixed_start=(2.0, 2.0, math.pi / 2),
                       fixed_goal=(8.0, 2.0), reward=RewardWeights(distg=8.0, distg_mode=mode))
    return NavEnv(cfg, batch_size=2, seed=0)


def test_geodesic_reward_pays_for_heading_to_the_gap(tmp_path):
    # Start west of the wall facing north, goal straight east behind it: driving north (to the gap)
    # moves away from the goal in a straight line but closer along the path.
    terms = {}
    for mode in ("delta", "geodesic"):
        env = _env(tmp_path, mode)
        td = env.reset()
        td["action"] = torch.tensor([[1.0, 0.0], [1.0, 0.0]])
        out = env.step(td)["next"]
        terms[mode] = out["reward_terms", "distg"]
        assert not out["done"].any()
    assert (terms["delta"] < 0).all()
    assert (terms["geodesic"] > 0).all()
    # 0.2 m north, the path to the gap's corner at ~(4.75, 8.15) points 66 deg off east: progress ~0.18 m.
    assert terms["geodesic"].mean().item() == pytest.approx(8.0 * 0.2 * math.cos(math.atan2(2.75, 6.15)), abs=0.25)


def test_geodesic_reward_is_potential_based_over_an_episode(tmp_path):
    # Whatever the robot does, the summed progress equals 8 x (start path distance - final path distance).
    env = _env(tmp_path, "geodesic")
    td = env.reset()
    start = env.path_dist.clone()
    total = torch.zeros(2)
    gen = torch.Generator().manual_seed(3)
    for _ in range(30):
        td["action"] = torch.stack((torch.rand(2, generator=gen) * 0.8, torch.rand(2, generator=gen) * 2 - 1), -1)
        out = env.step(td)["next"]
        if out["done"].any():
            break
        total += out["reward_terms", "distg"]
        td = out
    torch.testing.assert_close(total, 8.0 * (start - env.path_dist), atol=1e-3, rtol=1e-4)


def test_difficulty_and_reward_share_the_graph():
    from trl_nav.eval.difficulty import geodesic_distance

    world = _gap_world()
    d = geodesic_distance(world, np.array([[2.0, 2.0]]), np.array([[8.0, 2.0]]), radius_m=0.3)
    f = distances_from(world, np.array([[8.0, 2.0]]), radius_m=0.3)
    i, j = int(2.0 / world.raster_res_m), int(2.0 / world.raster_res_m)
    assert f[0, i, j] == pytest.approx(d[0])
    assert ("grid_graph", 0.3, 0.0, 0.0) in world._cache


def test_inflation_makes_paths_near_walls_cost_more():
    from trl_nav.sim.reward import RewardWeights

    world = _gap_world()
    goal = np.array([[2.5, 5.0]])
    plain = distances_from(world, goal, 0.15)[0]
    infl = distances_from(world, goal, 0.15, inflation_m=0.8, inflation_cost=3.0)[0]
    assert ("grid_graph", 0.15, 0.8, 3.0) in world._cache and ("grid_graph", 0.15, 0.0, 0.0) in world._cache
    near, mid = (45, 50), (35, 50)  # cell centres x = 4.55 (0.35 m from the wall) and 3.55 m, y = 5.05
    assert plain[near] == pytest.approx(2.05, abs=0.1)
    assert infl[near] > plain[near] + 0.3  # the last half metre hugs the wall: it costs more
    assert infl[mid] == pytest.approx(plain[mid])  # 1.35 m from every wall: plain length
    with pytest.raises(ValueError, match="inflation"):
        RewardWeights(distg_mode="geodesic", path_inflation_m=-1.0)


def test_bounded_pair_searches_equal_unbounded_dijkstra_through_detours_and_walls(monkeypatch):
    """SPL's shortest paths search the map only so far (doubling the bound when a goal is not reached): the
    lengths are an unbounded Dijkstra's bit for bit, behind a long detour and for a goal sealed off (∞, no
    search)."""
    from scipy.sparse.csgraph import dijkstra

    import trl_nav.eval.difficulty as diff
    from trl_nav.sim.geodesic import grid_graph

    sealed = box(7.0, 4.0, 9.5, 6.5).difference(box(7.2, 4.2, 9.3, 6.3))  # a closed room east of the wall
    world = world_map_from_polygons("gap+room", (0.0, 0.0, 10.0, 10.0), [WALL, sealed])
    start = np.array([[4.5, 1.0], [1.0, 9.0], [2.0, 2.0], [2.0, 2.0]])
    goal = np.array([[5.5, 1.0], [9.0, 9.0], [3.0, 2.5], [8.25, 5.25]])  # 1 m apart through the wall; in the room
    searched = []
    monkeypatch.setattr(diff, "dijkstra", lambda *a, **k: searched.append(k["limit"]) or dijkstra(*a, **k))
    got = diff.geodesic_distance(world, start, goal, 0.3)
    graph, node = grid_graph(world, 0.3)
    si, sj = diff._cells(world, start)
    gi, gj = diff._cells(world, goal)
    full = dijkstra(graph, directed=False, indices=node[si, sj])[np.arange(4), node[gi, gj]]
    assert np.array_equal(got, full)
    assert got[0] > 14.0 and math.isinf(got[3])  # around the wall's end; the sealed room
    assert len(searched) == 3 + 3 and max(searched) == 24.0  # the detour's bound doubled 3 -> 24 m, not unbounded


def test_distance_fields_are_planned_once_per_goal_and_equal_fresh_ones(monkeypatch):
    """A process-wide cache keeps fields by map content, graph and goal cell: the second request of a goal runs
    no Dijkstra and returns the same values as a fresh search (float32, as GeodesicDistance holds them); the
    cache stays within its bytes, oldest out first."""
    import trl_nav.sim.geodesic as geo_mod
    from trl_nav.sim.geodesic import FieldCache, distance_fields

    world = _gap_world()
    cache = FieldCache(max_bytes=10**9)
    calls = []
    real = geo_mod.dijkstra
    monkeypatch.setattr(geo_mod, "dijkstra", lambda *a, **k: calls.append(len(k["indices"])) or real(*a, **k))
    goals = np.array([[8.0, 2.0], [2.0, 7.0], [8.0, 2.01]])  # the first and the last share a cell
    a = distance_fields(world, goals, 0.15, 0.8, 3.0, cache=cache)
    assert calls == [2]  # two distinct goal cells
    b = distance_fields(world, goals[::-1], 0.15, 0.8, 3.0, cache=cache)
    assert calls == [2] and cache.hits == 2
    assert torch.equal(b, a.flip(0))
    fresh = torch.as_tensor(distances_from(world, goals, 0.15, 0.8, 3.0), dtype=torch.float32)
    assert a.dtype == torch.float32 and torch.equal(a, fresh)
    distance_fields(world, goals[:1], 0.15, cache=cache)  # another graph (no inflation): another field
    assert calls == [2, 2, 1]  # (the second: distances_from above)
    one = next(iter(cache._items.values())).nbytes
    small = FieldCache(max_bytes=2 * one)
    distance_fields(world, np.array([[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]), 0.15, cache=small)
    assert small.bytes == 2 * one and len(small._items) == 2
    with pytest.raises(ValueError, match="max_bytes"):
        FieldCache(-1)


def test_field_cache_size_comes_from_the_environment(monkeypatch):
    import trl_nav.sim.geodesic as geo_mod

    monkeypatch.setenv("TRL_NAV_FIELD_CACHE_MB", "12")
    assert geo_mod._cache_mb() == 12
    for bad in ("lots", "-3", "1.5"):
        monkeypatch.setenv("TRL_NAV_FIELD_CACHE_MB", bad)
        with pytest.raises(ValueError, match="TRL_NAV_FIELD_CACHE_MB"):
            geo_mod._cache_mb()


def test_host_lookup_equals_torch_lookup_bit_for_bit():
    """lookup_numpy (the path descent's host lookup) gives lookup's float32 values exactly: blocked corners,
    points outside the raster, per-row origins, pooled fields by index, one or many points per row."""
    from trl_nav.sim.geodesic import lookup_numpy

    gen = torch.Generator().manual_seed(0)
    kinds = set()
    for res in (0.1, 0.05, 0.25):
        f = torch.rand(5, 41, 33, generator=gen) * 50
        f[torch.rand(5, 41, 33, generator=gen) < 0.2] = float("inf")
        f[:, 5:30, 5:25] = float("inf")  # an obstacle: points deep inside read ∞
        index = torch.randint(0, 5, (6,), generator=gen)
        origin = torch.randn(6, 2, generator=gen)
        span = torch.tensor([41 * res, 33 * res])
        xy = origin[:, None] + torch.rand(6, 50, 2, generator=gen) * 1.4 * span - 0.2 * span
        for q in (xy, xy[:, 0]):
            a = lookup(f, q, origin, res, index=index)
            b = lookup_numpy(f.numpy(), q.numpy(), origin.numpy(), res, index=index.numpy())
            assert b.dtype == np.float32 and torch.equal(a, torch.from_numpy(b))
            kinds |= {bool(v) for v in torch.isinf(a).flatten()}
    assert kinds == {True, False}  # both kinds of points were checked
