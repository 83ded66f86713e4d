"""World kernels against exact references."""

import math

import numpy as np
import shapely
import torch
from shapely.geometry import LineString, Point

from trl_nav.maps import load_map
from trl_nav.sim.collision import swept_disc_distance, swept_wall_distance
from trl_nav.sim.geometry import wrap_angle
from trl_nav.sim.kinematics import step_unicycle
from trl_nav.sim.lidar import beam_angles, cast_rays
from trl_nav.sim.sampling import FreeSpaceSampler


def _shapely_ranges(origin, heading, angles, range_max, segments, circles):
    geoms = [LineString([(s[0], s[1]), (s[2], s[3])]) for s in segments]
    geoms += [Point(c[0], c[1]).buffer(c[2], quad_segs=256).exterior for c in circles if c[2] > 0]
    scene = shapely.union_all(geoms)
    out = []
    for a in angles:
        end = (origin[0] + range_max * math.cos(heading + a), origin[1] + range_max * math.sin(heading + a))
        hit = LineString([tuple(origin), end]).intersection(scene)
        if hit.is_empty:
            out.append(range_max)
        else:
            pts = [g for g in getattr(hit, "geoms", [hit])]
            out.append(min(Point(origin).distance(p) for p in pts))
    return np.array(out)


def test_lidar_matches_shapely_reference_on_random_states():
    world = load_map("train")
    index = world.segment_index(5.0)
    sampler = FreeSpaceSampler(world, 0.4, 0.35)
    gen = torch.Generator().manual_seed(3)
    b = 12
    pos, _ = sampler.draw((b,), gen)
    heading = (torch.rand(b, generator=gen) * 2 - 1) * math.pi
    circles = torch.cat((pos[:, None] + torch.randn(b, 3, 2, generator=gen) * 2.0, torch.full((b, 3, 1), 0.3)), -1)
    angles = beam_angles(64, 220.0)
    ranges = cast_rays(pos, heading, angles, 5.0, index.candidates(pos), circles)
    for i in range(b):
        inside = (torch.linalg.vector_norm(circles[i, :, :2] - pos[i], dim=-1) < 0.3).any()
        if inside:
            continue
        ref = _shapely_ranges(pos[i].double().numpy(), float(heading[i]), angles.double().numpy(), 5.0,
                              world.segments, circles[i].double().numpy())
        # The circle reference is a 1024-gon; its chord error is ~1.5e-6 m at r = 0.3 m.
        assert np.abs(ranges[i].double().numpy() - ref).max() < 1e-4, i


def test_segment_index_is_complete():
    """The indexed candidates give the same scan as testing every segment of the map."""
    world = load_map("building2")
    index = world.segment_index(5.0)
    sampler = FreeSpaceSampler(world, 0.4, 0.35)
    gen = torch.Generator().manual_seed(0)
    pos, _ = sampler.draw((64,), gen)
    heading = torch.rand(64, generator=gen) * 6.28
    angles = beam_angles()
    allseg = torch.as_tensor(world.segments, dtype=torch.float32)[None].expand(64, -1, -1)
    a = cast_rays(pos, heading, angles, 5.0, index.candidates(pos))
    b = cast_rays(pos, heading, angles, 5.0, allseg)
    assert torch.allclose(a, b, atol=1e-5)
    assert index.cells.shape[1] < len(world.segments) / 5  # the index really prunes


def test_segment_index_lists_every_segment_within_reach_and_no_other():
    """Each cell lists exactly the segments within the radius (+ half a cell diagonal) of its centre, ascending: the
    bounding-box prefilter of build_segment_index leaves out only segments that are farther, on a random soup of
    long and short segments and on a map without any."""
    from trl_nav.sim.world_map import _segment_distances_np, build_segment_index

    rng = np.random.default_rng(3)
    a = rng.uniform(0, 40, (300, 2))
    segs = np.concatenate((a, a + rng.normal(0, 1.0, (300, 2)) * rng.choice([0.2, 3.0, 15.0], (300, 1))), 1)
    for radius in (0.5, 5.0):
        index = build_segment_index(segs, (0.0, 0.0, 40.0, 30.0), radius, 1.0)
        cx, cy = np.meshgrid(np.arange(40) + 0.5, np.arange(30) + 0.5, indexing="ij")
        d = _segment_distances_np(np.stack((cx, cy), -1).reshape(-1, 2), segs)
        cells = index.cells.numpy()
        for i, row in enumerate(d):
            want = np.nonzero(row <= radius + math.sqrt(2) / 2)[0]
            assert np.array_equal(cells[i, : len(want)], want) and (cells[i, len(want):] == len(segs)).all()
    empty = build_segment_index(np.zeros((0, 4)), (0.0, 0.0, 5.0, 5.0), 1.0)
    assert empty.cells.shape == (25, 1) and (empty.cells == 0).all()


def test_beam_layout():
    a = beam_angles(64, 220.0)
    assert a.shape == (64,)
    assert math.isclose(float(a[0]), -math.radians(110), abs_tol=1e-6)
    assert math.isclose(float(a[-1]), math.radians(110), abs_tol=1e-6)


def test_unicycle_midpoint_and_wrap():
    p = step_unicycle(torch.tensor([0.0, 0.0, math.pi - 0.05]), torch.tensor([1.0, 1.0]), 0.2)
    assert p[2] < 0  # wrapped past pi
    straight = step_unicycle(torch.zeros(3), torch.tensor([1.0, 0.0]), 0.2)
    assert torch.allclose(straight, torch.tensor([0.2, 0.0, 0.0]))
    turn = step_unicycle(torch.zeros(3), torch.tensor([1.0, 1.0]), 0.2)
    assert math.isclose(float(turn[1]), 0.2 * math.sin(0.1), rel_tol=1e-6)
    assert torch.allclose(wrap_angle(torch.tensor([3 * math.pi, -math.pi])), torch.tensor([math.pi, math.pi]))


def test_fast_agent_cannot_tunnel_through_robot():
    """A 5.1 m/s agent (1.02 m per step) meets a robot driving at it at 1 m/s: both end-of-step
    samples are 0.61 m apart (no overlap), yet the discs pass through each other mid-step."""
    robot0, robot1 = torch.tensor([[0.0, 0.0]]), torch.tensor([[-0.2, 0.0]])
    agent0, agent1 = torch.tensor([[[-0.61, 0.0]]]), torch.tensor([[[0.41, 0.0]]])
    assert float(torch.linalg.vector_norm(agent0[:, 0] - robot0, dim=-1)) >= 0.6
    assert float(torch.linalg.vector_norm(agent1[:, 0] - robot1, dim=-1)) >= 0.6
    assert float(swept_disc_distance(robot0, robot1, agent0, agent1)) < 1e-6


def test_swept_wall_collision_catches_a_crossing_step():
    wall = torch.tensor([[[1.0, -1.0, 1.0, 1.0]]])
    p0, p1 = torch.tensor([[0.5, 0.0]]), torch.tensor([[1.5, 0.0]])
    assert float(swept_wall_distance(p0, p1, wall)) == 0.0
    p1 = torch.tensor([[0.6, 0.0]])
    assert math.isclose(float(swept_wall_distance(p0, p1, wall)), 0.4, rel_tol=1e-6)


def test_chunked_ray_casting_is_bit_identical_to_one_call():
    from trl_nav.sim.lidar import cast_rays, cast_rays_chunked

    g = torch.Generator().manual_seed(0)
    b, k, m = 150, 12, 5  # 150 rows: two full blocks of 64 and a remainder
    args = (torch.rand(b, 2, generator=g) * 4 - 2, torch.rand(b, generator=g) * 6, beam_angles(64, 220.0), 5.0,
            torch.rand(b, k, 4, generator=g) * 8 - 4,
            torch.cat((torch.rand(b, m, 2, generator=g) * 4 - 2, torch.rand(b, m, 1, generator=g) * 0.4), -1))
    one = cast_rays(*args)
    assert torch.equal(cast_rays_chunked(cast_rays, *args, chunk=64), one)
    assert torch.equal(cast_rays_chunked(cast_rays, *args[:5], None, chunk=7), cast_rays(*args[:5]))
    assert torch.equal(cast_rays_chunked(cast_rays, *args, chunk=0), one)


def test_casting_only_the_reachable_discs_gives_the_same_ranges():
    """reachable_discs drops the pedestrians no beam can reach: the ranges are the same, bit for bit, with a
    sensor inside a disc, discs just inside and just outside the range, absent discs and rows with none."""
    from trl_nav.sim.lidar import reachable_discs

    gen = torch.Generator().manual_seed(0)
    b, m, rmax = 64, 30, 5.0
    origins = torch.rand(b, 2, generator=gen) * 30
    headings = (torch.rand(b, generator=gen) * 2 - 1) * math.pi
    circles = torch.cat((torch.rand(b, m, 2, generator=gen) * 30, torch.full((b, m, 1), 0.3)), -1)
    circles[:, ::5, 2] = 0.0  # absent agents
    circles[0, 1, :2] = origins[0] + torch.tensor([0.1, 0.0])  # the sensor inside a disc: reads 0
    circles[1, 1, :2] = origins[1] + torch.tensor([rmax + 0.29, 0.0])  # touches the range along the heading
    circles[1, 2, :2] = origins[1] + torch.tensor([rmax + 0.31, 0.0])  # just beyond it
    headings[1] = 0.0
    circles[2, :, :2] = origins[2] + 20.0  # a row with no reachable disc
    angles = beam_angles(64, 220.0)
    segments = load_map("train").segment_index(rmax).candidates(origins)
    full = cast_rays(origins, headings, angles, rmax, segments, circles)
    culled = reachable_discs(origins, circles, rmax)
    assert culled is not None and culled.shape[1] < m
    assert torch.equal(cast_rays(origins, headings, angles, rmax, segments, culled), full)
    assert float(full[0].max()) == 0.0 and float(full[1, 32]) < rmax
    assert reachable_discs(origins[2:3], circles[2:3], rmax) is None
    far = circles.clone()
    far[..., :2] += 1000.0
    assert reachable_discs(origins, far, rmax) is None
    # The env's eager path at large B: rows sorted by list length, blocks of 32 / 4, discs culled per block /
    # over the batch, against every row over its full padded list and every disc.
    from trl_nav.sim.lidar import cast_rays_sorted

    index = load_map("train").segment_index(rmax)
    full = cast_rays(origins, headings, angles, rmax, index.candidates(origins), circles)
    for block in (32, 4):
        sorted_ = cast_rays_sorted(origins, headings, angles, rmax, index, circles, chunk=64, block=block, cull=True)
        assert torch.equal(sorted_, full)


def test_windowed_ray_casting_is_bit_identical_to_every_beam():
    """Each narrow object against only the beams around its bearing (ARP's local maps): the same ranges as
    casting every beam against everything, on random scenes, scans' local maps and the degenerate cases; discs of
    each tier (the tiny window, the wider one, every beam) were cast."""
    from trl_nav.sim.lidar import TINY_HALF, _narrow_windows, cast_rays_windowed
    from trl_nav.transforms.robot_pedestrian_propagation import local_map

    g = torch.Generator().manual_seed(0)
    angles = beam_angles(64)
    local_segments, tiers = 0, torch.zeros(3)
    for trial in range(60):
        b = 16
        o = (torch.rand(b, 2, generator=g) - 0.5) * 4
        h = (torch.rand(b, generator=g) - 0.5) * 7
        if trial % 3 == 0:  # segments of every length
            segs = (torch.rand(b, 40, 4, generator=g) - 0.5) * 12
            segs[:, :5, 2:] = segs[:, :5, :2] + 0.2 * torch.randn(b, 5, 2, generator=g)
            discs = torch.zeros(b, 0, 3)
        else:  # a scan's local map: short segments between neighbouring returns, isolated returns
            rng = 0.3 + 4.7 * torch.rand(b, 64, generator=g)
            rng = torch.where(torch.rand(b, 64, generator=g) < 0.2, torch.full_like(rng, 5.0), rng)
            rng = torch.where(torch.rand(b, 64, generator=g) < 0.5, rng.roll(1, 1) + 0.02, rng).clamp(max=5.0)
            segs, discs = local_map(rng, angles, 5.0, torch.zeros(b, 0, 2), torch.zeros(b, 0, dtype=torch.bool))
            local_segments += int(segs.shape[1])
        people = torch.cat(((torch.rand(b, 12, 2, generator=g) - 0.5) * 8,
                            (torch.rand(b, 12, 1, generator=g) * 0.5 - 0.1).clamp_min(0)), -1)
        circles = torch.cat((people, discs), 1)
        circles[0, 0, :2], circles[0, 0, 2] = o[0], 0.3  # the sensor inside a disc
        segs[1, 0] = torch.cat((o[1] - 0.5, o[1] + 0.5))  # a segment through the sensor
        segs[2, 1] = torch.cat((o[2] + 0.003, o[2] + 0.5))  # an end point at the sensor
        assert torch.equal(cast_rays_windowed(o, h, angles, 5.0, segs, circles),
                           cast_rays(o, h, angles, 5.0, segs, circles))
        assert torch.equal(cast_rays_windowed(o, h, angles, 5.0, segs), cast_rays(o, h, angles, 5.0, segs))
        oc, r = circles[..., :2] - o[:, None], circles[..., 2]
        rho = oc.norm(dim=-1)
        halfw = torch.asin((r / rho.clamp_min(1e-12)).clamp(max=1.0))
        rel = wrap_angle(torch.atan2(oc[..., 1], oc[..., 0]) - h[:, None])  # bearing from the heading
        tiny = _narrow_windows(rel, halfw, rho <= r + 0.01, angles, TINY_HALF)[0] & (r > 0)
        mid = _narrow_windows(rel, halfw, rho <= r + 0.01, angles, 6)[0] & (r > 0) & ~tiny
        tiers += torch.stack((tiny.sum(), mid.sum(), ((r > 0) & ~tiny & ~mid).sum()))
    assert local_segments > 500  # local maps were cast
    assert bool((tiers > 50).all()), tiers
