"""Start/goal sampling: ED and PD rules, and bounded failure."""

import time

import numpy as np
import pytest
import torch
from shapely.geometry import box

from trl_nav.envs.config import NavEnvConfig
from trl_nav.maps import load_map
from trl_nav.maps.polygon import world_map_from_polygons
from trl_nav.sim.goals import GoalSampler
from trl_nav.sim.rrt import BatchedRRT
from trl_nav.sim.sampling import FreeSpaceSampler, SamplingError, sample_start_goal_ed


def _clearance(world, pts):
    from trl_nav.sim.geometry import point_segment_distance

    seg = torch.as_tensor(world.segments, dtype=torch.float32)
    return point_segment_distance(pts[:, None, :], seg[None])[0].amin(-1)


def test_ed_pairs_respect_distance_clearance_and_connectivity():
    world = load_map("building2")
    s = GoalSampler(world, NavEnvConfig(map="building2"))
    gen = torch.Generator().manual_seed(0)
    start, goal = s.sample(200, gen)
    d = torch.linalg.vector_norm(goal - start, dim=-1)
    assert (d >= 5.0).all() and (d <= 10.0).all()
    assert (_clearance(world, start) >= 0.5).all() and (_clearance(world, goal) >= 0.5).all()
    lab = world.components(0.35)
    i0, j0 = world.world_to_cell(start)
    i1, j1 = world.world_to_cell(goal)
    assert np.array_equal(lab[i0.numpy(), j0.numpy()], lab[i1.numpy(), j1.numpy()])


def test_pd_pairs_have_rrt_paths_in_range():
    world = load_map("train")
    cfg = NavEnvConfig(map="train", goal_mode="pd")
    s = GoalSampler(world, cfg)
    gen = torch.Generator().manual_seed(1)
    start, goal = s.sample(16, gen)
    rrt = BatchedRRT(world, 0.35)
    length = rrt.path_length(start, goal, torch.Generator().manual_seed(2))
    euclid = torch.linalg.vector_norm(goal - start, dim=-1)
    # A fresh RRT may find a different (longer or shorter) path; the accepted one was 5-10 m,
    # and no path can be shorter than the straight line.
    assert (euclid <= 10.0 + 1e-4).all()
    assert (length[torch.isfinite(length)] >= euclid[torch.isfinite(length)] - 1e-4).all()


def test_rrt_detours_around_a_wall():
    walls = [box(4.8, 0.0, 5.2, 8.0)]  # a wall with a gap at the top
    world = world_map_from_polygons("wall", (0.0, 0.0, 10.0, 10.0), walls)
    rrt = BatchedRRT(world, 0.35, margin_m=9.0)
    gen = torch.Generator().manual_seed(0)
    length = rrt.path_length(torch.tensor([[2.5, 2.0]]), torch.tensor([[7.5, 2.0]]), gen)
    assert 5.0 + 2 * 5.0 < float(length) < 25.0  # must go up and over the wall end at y = 8


def test_impossible_request_fails_fast_with_a_clear_error():
    world = load_map("empty")
    sampler = FreeSpaceSampler(world, 0.5, 0.35)
    t0 = time.perf_counter()
    with pytest.raises(SamplingError, match="could not find start/goal pairs 40.0-50.0 m"):
        sample_start_goal_ed(sampler, 4, torch.Generator().manual_seed(0), (40.0, 50.0))
    assert time.perf_counter() - t0 < 10.0
    with pytest.raises(SamplingError, match="clearance"):
        FreeSpaceSampler(world, 50.0, 0.35)


def test_short_goals_on_a_pool_of_maps_are_found_in_the_ring_around_the_start():
    # Over a pool, goal candidates drawn anywhere rarely land within 1.5-3 m of the start; with few rounds the
    # first pass leaves rows open (it did in training by chance), the second draws them in the ring around the start.
    from trl_nav.maps import load_pool

    world = load_pool(("empty", "train", "building1", "building2", "building3"))
    sampler = FreeSpaceSampler(world, 0.5, 0.35)
    gen = torch.Generator().manual_seed(0)
    s, g = sample_start_goal_ed(sampler, 64, gen, (1.5, 3.0), tries=16, rounds=4)
    d = torch.linalg.vector_norm(g - s, dim=-1)
    assert bool(((d >= 1.5) & (d <= 3.0)).all())
    assert torch.equal(sampler.label_at(s), sampler.label_at(g))


def test_draws_index_the_cell_centres_computed_once():
    """``FreeSpaceSampler.draw`` / ``draw_in`` index cell centres computed once: the same points as converting the
    drawn cells each time, and points in sampleable cells of the drawn labels (the jitter stays inside the cell)."""
    world = load_map("building2")
    sampler = FreeSpaceSampler(world, 0.5, 0.35)
    assert torch.equal(sampler.centres, world.cell_centres(sampler.cells))
    gen = torch.Generator().manual_seed(0)
    pts, labels = sampler.draw((4, 50), gen)
    assert bool((sampler.sampleable_label(pts) >= 0).all()) and torch.equal(sampler.sampleable_label(pts), labels)
    inside = sampler.draw_in(labels[:, 0], 30, gen)
    assert torch.equal(sampler.sampleable_label(inside), labels[:, :1].expand(-1, 30))
