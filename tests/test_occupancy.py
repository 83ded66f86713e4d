"""The robot's own occupancy grid (sim.occupancy.ScanGrid) and the path fields planned on it (geodesic.grid_fields)."""

import math

import numpy as np
import pytest
import torch

from trl_nav.sim.geodesic import grid_fields
from trl_nav.sim.lidar import beam_angles, cast_rays
from trl_nav.sim.occupancy import ScanGrid


def _scan_of_wall(xy, heading, x_wall=3.0):
    """A 64-beam, 220° scan of a wall x = x_wall from y = -10 to 10 (5 m range)."""
    seg = torch.tensor([[[x_wall, -10.0, x_wall, 10.0]]]).expand(xy.shape[0], 1, 4)
    return cast_rays(xy, heading, beam_angles(64, 220.0), 5.0, seg)


def test_a_scan_marks_its_returns_clears_the_beams_and_leaves_the_rest_unknown():
    grid = ScanGrid(2, size_m=10.0, res_m=0.2)
    xy, heading = torch.zeros(2, 2), torch.zeros(2)
    grid.place(torch.tensor([True, True]), torch.zeros(2, 2))
    ranges = _scan_of_wall(xy, heading)
    ranges[1] = float("nan")  # row 1: a dead scanner
    grid.update(xy, heading, ranges, beam_angles(64, 220.0), 5.0)
    probe = torch.tensor([[[3.0, 0.0], [1.5, 0.0], [4.0, 0.0], [-3.0, 0.0]]]).expand(2, 4, 2)
    i, j, _ = grid.cells(probe)
    lo = grid.logodds[torch.arange(2)[:, None], i, j]
    assert lo[0, 0] > 0 and lo[0, 1] < 0  # the wall is occupied, the space before it free
    assert lo[0, 2] == 0 and lo[0, 3] == 0  # behind the wall and behind the robot (outside the 220°): unknown
    assert bool((grid.logodds[1] == 0).all())  # a dead scan is no evidence: it neither marks nor clears
    assert bool(grid.occupied_at(probe)[0, 0]) and not bool(grid.occupied_at(probe)[0, 1])


def test_a_cell_changes_its_mind_once_the_beams_cross_it_again():
    grid = ScanGrid(1, size_m=10.0, res_m=0.2)
    xy, heading, angles = torch.zeros(1, 2), torch.zeros(1), beam_angles(64, 220.0)
    grid.place(torch.tensor([True]), torch.zeros(1, 2))
    person = torch.tensor([[[1.0, 0.0, 0.3]]])  # a person 1 m ahead, then gone
    seg = torch.tensor([[[3.0, -10.0, 3.0, 10.0]]])
    for _ in range(3):
        grid.update(xy, heading, cast_rays(xy, heading, angles, 5.0, seg, person), angles, 5.0)
    assert bool(grid.occupied_at(torch.tensor([[[0.7, 0.0]]]))[0, 0])
    steps = 0
    while bool(grid.occupied_at(torch.tensor([[[0.7, 0.0]]]))[0, 0]):
        grid.update(xy, heading, cast_rays(xy, heading, angles, 5.0, seg), angles, 5.0)
        steps += 1
    assert 1 <= steps <= 8  # bounded log-odds: a few clear scans undo a few marked ones
    grid.place(torch.tensor([True]), torch.ones(1, 2))
    assert bool((grid.logodds == 0).all()) and torch.equal(grid.origins, torch.full((1, 2), 1.0 - 5.0))


def test_bad_grid_options_are_refused():
    with pytest.raises(ValueError, match="hit > 0 > miss"):
        ScanGrid(1, 10.0, 0.2, hit=-1.0)
    with pytest.raises(ValueError, match="size_m >= 4 res_m"):
        ScanGrid(1, 0.5, 0.2)


def test_fields_go_around_what_was_seen_and_rows_do_not_share_edges():
    n, res = 50, 0.2  # 10 m windows
    occ = np.zeros((2, n, n), bool)
    occ[1, 25, 5:45] = True  # row 1: a wall x = 5 m from y = 1 to 9 m; row 0: nothing seen
    goals = np.array([[40, 25], [40, 25]])  # (8 m, 5 m)
    f = grid_fields(occ, goals, res, radius_m=0.2)
    start = (10, 25)  # (2 m, 5 m): the wall in between for row 1
    straight = 30 * res
    assert straight <= f[0][start] <= 1.09 * straight  # open: the straight line (8-neighbour metric)
    around = 2 * math.hypot(3.0, 4.2)  # to the wall's end and back, at least
    assert f[1][start] >= around - 0.3  # blocked: the detour round the wall's end
    assert np.isinf(f[1][25, 25]) and np.isfinite(f[1][25, 47])  # the wall's cells blocked, its end passable
    alone = grid_fields(occ[1:], goals[1:], res, radius_m=0.2)
    assert np.array_equal(alone[0], f[1])  # one row planned alone: the same field
    # a return beside the goal does not make it unreachable
    occ2 = np.zeros((1, n, n), bool)
    occ2[0, 41, 25] = True
    assert np.isfinite(grid_fields(occ2, goals[:1], res, radius_m=0.2)[0][start])


def test_near_occupied_is_the_disc_around_each_occupied_cell():
    grid = ScanGrid(2, size_m=4.0, res_m=0.2)
    grid.logodds[0, 10, 10] = 1.0  # row 0: one occupied cell; row 1: nothing
    near = grid.near_occupied(0.45)
    ii, jj = torch.meshgrid(torch.arange(grid.n), torch.arange(grid.n), indexing="ij")
    want = torch.hypot((ii - 10).float(), (jj - 10).float()) * 0.2 <= 0.45 + 1e-6
    assert torch.equal(near[0], want) and not bool(near[1].any())
    assert torch.equal(grid.near_occupied(0.1), grid.occupied())  # under a cell: the occupied cells themselves
