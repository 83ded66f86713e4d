"""Crowd models: SFM sanity, numerical robustness, CVM, replay."""

import math

import pytest
import torch

from trl_nav.envs.config import NavEnvConfig
from trl_nav.envs.nav_env import NavEnv
from trl_nav.maps import load_map
from trl_nav.sim.geometry import point_segment_distance
from trl_nav.sim.pedestrians import SocialForceParams, WaypointField, robot_spherical_force, social_force_step
from trl_nav.sim.replay import load_tracks


def test_sfm_agents_reach_their_targets_and_keep_off_walls():
    env = NavEnv(NavEnvConfig(map="train", num_agents=8, agent_model="sfm"), batch_size=4, seed=1)
    env.reset()
    crowd = env.crowd
    start_targets = crowd.target.clone()
    walls = load_map("train").segment_index(1.5)
    min_wall = float("inf")
    for _ in range(300):  # 60 s
        crowd.step(env.pose[:, :2], env.vel, env.pose[:, 2], env.rng)
        dw = point_segment_distance(crowd.pos[:, :, None, :], walls.candidates(crowd.pos))[0].amin(-1)
        min_wall = min(min_wall, float(dw.min()))
    changed = (crowd.target != start_targets).float().mean()
    assert changed > 0.5  # most agents reached their first target and drew a new one
    assert min_wall > 0.15  # centres never closer than half a radius to a wall
    speed = torch.linalg.vector_norm(crowd.vel, dim=-1)
    assert float(speed.max()) <= 1.2 + 1e-5


def test_no_nan_after_a_million_agent_steps_in_a_dense_crowd():
    # 16 envs x 125 agents x 500 steps = 1e6 agent-steps in the 20x20 m empty map (0.3 agents / m^2).
    env = NavEnv(NavEnvConfig(map="empty", num_agents=125, agent_model="sfm"), batch_size=16, seed=0)
    env.reset()
    c = env.crowd
    for _ in range(500):
        c.step(env.pose[:, :2], env.vel, env.pose[:, 2], env.rng)
    assert torch.isfinite(c.pos).all() and torch.isfinite(c.vel).all()
    x0, y0, x1, y1 = env.world.bounds
    assert (c.pos[..., 0] > x0).all() and (c.pos[..., 0] < x1).all()
    assert (c.pos[..., 1] > y0).all() and (c.pos[..., 1] < y1).all()


def test_head_on_pair_deflects():
    p = SocialForceParams()
    pos = torch.tensor([[[0.0, 0.0], [6.0, 0.05]]])
    vel = torch.tensor([[[1.0, 0.0], [-1.0, 0.0]]])
    direction = torch.tensor([[[1.0, 0.0], [-1.0, 0.0]]])
    walls = torch.full((1, 2, 1, 4), 1e6)
    active = torch.ones(1, 2, dtype=torch.bool)
    min_d = float("inf")
    for _ in range(40):
        pos, vel = social_force_step(pos, vel, direction, torch.ones(1, 2), active, walls, p, 0.2)
        min_d = min(min_d, float(torch.linalg.vector_norm(pos[0, 0] - pos[0, 1])))
    assert min_d > 0.4  # they side-step instead of walking through each other


def test_robot_awareness_flag():
    cfg = dict(map="empty", num_agents=1, agent_model="sfm")
    outs = []
    for see in (False, True):
        env = NavEnv(NavEnvConfig(**cfg, agents_see_robot=see), batch_size=1, seed=0)
        env.reset()
        env.pose[:] = torch.tensor([[10.0, 10.0, 0.0]])
        env.crowd.pos[:] = torch.tensor([[[10.6, 10.0]]])
        env.crowd.step(env.pose[:, :2], env.vel, env.pose[:, 2], env.rng)
        outs.append(env.crowd.pos.clone())
    assert not torch.equal(outs[0], outs[1])


def test_robot_spherical_force_formula():
    """Ferrer's person-robot force (SPEC §3.2): A exp((d0 - d)/B) along robot -> person, weighted 1 for a robot
    straight ahead of the walking direction, λ behind, λ + (1 - λ)/2 to the side."""
    p = SocialForceParams(robot_force="spherical")
    pos = torch.tensor([[[1.0, 0.0], [1.0, 0.0], [0.0, 1.5]]])
    direction = torch.tensor([[[-1.0, 0.0], [1.0, 0.0], [1.0, 0.0]]])  # toward, away, across
    f = robot_spherical_force(pos, direction, torch.zeros(1, 2), p)[0]
    mag = lambda d: p.robot_a * math.exp((p.robot_d0 - d) / p.robot_b)
    expect = torch.tensor([[mag(1.0), 0.0], [p.robot_lambda * mag(1.0), 0.0],
                           [0.0, (p.robot_lambda + 0.5 * (1 - p.robot_lambda)) * mag(1.5)]])
    torch.testing.assert_close(f, expect)


@pytest.mark.parametrize("law", ["hm", "spherical"])
def test_pedestrian_meeting_a_stopped_robot(law):
    """A pedestrian (1 m/s) aimed 0.3 m off the centre of a stopped robot: under the HM β term (point bodies) it
    brushes through the 0.6 m contact distance, under the spherical person-robot force it passes clear."""
    p = SocialForceParams(robot_force=law)
    pos, vel = torch.tensor([[[0.0, 0.3]]]), torch.tensor([[[1.0, 0.0]]])
    direction, walls = torch.tensor([[[1.0, 0.0]]]), torch.full((1, 1, 1, 4), 1e6)
    robot = (torch.tensor([[4.0, 0.0]]), torch.zeros(1, 2))
    closest = float("inf")
    for _ in range(60):
        pos, vel = social_force_step(pos, vel, direction, torch.ones(1, 1), torch.ones(1, 1, dtype=torch.bool),
                                     walls, p, 0.2, robot)
        closest = min(closest, float(torch.linalg.vector_norm(pos[0, 0] - robot[0][0])))
    assert float(pos[0, 0, 0]) > 8.0  # it got past
    assert (closest < 0.6) if law == "hm" else (closest > 0.7)


def test_robot_force_config_and_crowd_version():
    from trl_nav.envs.crowds import SocialForceCrowd, crowd_version

    default = NavEnvConfig(map="empty", num_agents=3)
    assert default.agents_see_robot and default.agent_robot_force == "spherical"  # SPEC O-17's decision
    blind = NavEnvConfig(map="empty", num_agents=3, agents_see_robot=False)
    hm = NavEnvConfig(map="empty", num_agents=3, agent_robot_force="hm")
    # cells of blind and HM-aware crowds keep their stored version; the spherical law is named in it
    assert crowd_version(blind) == crowd_version(hm) == SocialForceCrowd.VERSION
    assert crowd_version(default) == f"{SocialForceCrowd.VERSION}+robot-spherical(2.66,0.79,0.4,0.59)"
    assert crowd_version(NavEnvConfig(map="empty", num_agents=3, agent_robot_sphere=(3.0, 0.79, 0.4, 0.59))) \
        != crowd_version(default)
    with pytest.raises(ValueError, match="agent_robot_force"):
        NavEnvConfig(map="empty", agent_robot_force="ferrer")
    with pytest.raises(ValueError, match="robot_force"):
        SocialForceParams(robot_force="ferrer")
    with pytest.raises(ValueError, match="agent_robot_sphere"):
        NavEnvConfig(map="empty", agent_robot_sphere=(2.66, 0.0, 0.4, 0.59))
    with pytest.raises(ValueError, match="agent_robot_sphere"):
        NavEnvConfig(map="empty", agent_robot_sphere=(2.66, 0.79, 0.4, 1.5))


def test_agents_see_robot_p_draws_per_episode_which_crowds_see_the_robot():
    """Per episode a row's pedestrians see the robot with probability agents_see_robot_p: each row then steps as
    an aware or a blind crowd does, and a partial reset keeps the other rows' draws."""
    from trl_nav.envs.crowds import crowd_version

    cfg = dict(map="empty", num_agents=4, agent_model="sfm")
    env = NavEnv(NavEnvConfig(**cfg, agents_see_robot_p=0.5), batch_size=32, seed=3)
    env.reset()
    c = env.crowd
    sees = c.sees.clone()
    assert 0 < int(sees.sum()) < 32
    env.pose[:, :2] = c.pos[:, 0] + torch.tensor([0.7, 0.0])  # a robot next to every row's first pedestrian
    state = (c.pos.clone(), c.vel.clone())
    c.step(env.pose[:, :2], env.vel, env.pose[:, 2], env.rng)
    for see in (False, True):
        other = NavEnv(NavEnvConfig(**cfg, agents_see_robot=see), batch_size=32, seed=3)
        other.reset()
        for k in SocialForceParams.__dataclass_fields__:
            assert getattr(other.crowd.params, k) == getattr(c.params, k)
        for k in ("v0", "target", "stream", "redraws", "active"):
            setattr(other.crowd, k, getattr(c, k).clone())
        other.crowd.pos, other.crowd.vel = state[0].clone(), state[1].clone()
        other.crowd.step(env.pose[:, :2], env.vel, env.pose[:, 2], other.rng)
        rows = sees if see else ~sees
        torch.testing.assert_close(other.crowd.pos[rows], c.pos[rows], rtol=0, atol=0)
        assert not torch.equal(other.crowd.pos[~rows], c.pos[~rows])
    from tensordict import TensorDict

    mask = torch.zeros(32, 1, dtype=torch.bool)
    mask[:4] = True
    env._reset(TensorDict({"_reset": mask}, batch_size=[32]))
    assert torch.equal(env.crowd.sees[4:], sees[4:])
    assert crowd_version(env.cfg).endswith("-p0.5")
    with pytest.raises(ValueError, match="agents_see_robot_p"):
        NavEnvConfig(**cfg, agents_see_robot_p=1.5)
    with pytest.raises(ValueError, match="agents_see_robot_p"):
        NavEnvConfig(**cfg, agents_see_robot=False, agents_see_robot_p=0.5)


def test_waypoint_field_leads_around_walls():
    world = load_map("train")
    field = WaypointField(world, 0.3, "cpu", num_targets=4)
    pos = torch.tensor([[[3.0, 3.0]]])
    target = torch.zeros(1, 1, dtype=torch.long)
    p = SocialForceParams()
    vel = torch.zeros(1, 1, 2)
    walls_idx = world.segment_index(1.5)
    for _ in range(600):
        d, arrived = field.direction(pos, target)
        if bool(arrived.all()):
            break
        pos, vel = social_force_step(pos, vel, d, torch.ones(1, 1), torch.ones(1, 1, dtype=torch.bool),
                                     walls_idx.candidates(pos), p, 0.2)
    assert bool(arrived.all())


def test_cvm_agents_move_straight():
    env = NavEnv(NavEnvConfig(map="empty", num_agents=2, agent_model="cvm"), batch_size=1, seed=0)
    env.reset()
    env.crowd.pos[:] = torch.tensor([[[5.0, 5.0], [8.0, 8.0]]])
    env.crowd.vel[:] = torch.tensor([[[1.0, 0.0], [0.0, -0.5]]])
    for _ in range(5):
        env.crowd.step(env.pose[:, :2], env.vel, env.pose[:, 2], env.rng)
    assert torch.allclose(env.crowd.pos, torch.tensor([[[6.0, 5.0], [8.0, 7.5]]]), atol=1e-5)


def _write_tracks(path):
    rows = ["# frame id x y"]
    for f in range(0, 50, 10):  # ETH-style frame numbers stepping by 10 at 2.5 Hz
        rows.append(f"{f} 1 {1.0 + 0.4 * f / 10:.2f} 2.0")
        if f >= 20:
            rows.append(f"{f} 7 5.0 {3.0 - 0.2 * (f - 20) / 10:.2f}")
    path.write_text("\n".join(rows) + "\n")


def test_replay_tracks_interpolate_to_dt(tmp_path):
    p = tmp_path / "tracks.txt"
    _write_tracks(p)
    tr = load_tracks(p, fps=2.5, dt=0.2, offset=(10.0, 0.0))
    assert tr.num_steps == 9  # 1.6 s recording at 0.2 s
    assert math.isclose(float(tr.pos[1, 0, 0]), 10.0 + 1.0 + 0.2, rel_tol=1e-5)  # 1 m/s, half a sample
    assert not bool(tr.active[0, 1]) and bool(tr.active[4, 1])
    assert torch.allclose(tr.vel[2, 0], torch.tensor([1.0, 0.0]), atol=1e-4)


def test_replay_crowd_in_env(tmp_path):
    p = tmp_path / "tracks.txt"
    _write_tracks(p)
    env = NavEnv(NavEnvConfig(map="empty", num_agents=2, agent_model="replay", replay_file=str(p),
                              replay_offset=(5.0, 5.0)), batch_size=2, seed=0)
    td = env.rollout(12, break_when_any_done=False)
    assert torch.isfinite(td["truth", "agent_pos"]).all()


def test_replay_episodes_start_with_a_whole_episode_of_recording_left(tmp_path, caplog):
    """A replayed crowd does not vanish before the time limit: every start time leaves ``max_steps`` of the
    recording (zara01, 360 s); a recording shorter than one episode is warned about and starts anywhere in it."""
    import logging
    from pathlib import Path

    zara = str(Path(__file__).parent / "data" / "trajectories" / "zara1.txt")
    env = NavEnv(NavEnvConfig(map="empty", num_agents=24, agent_model="replay", replay_file=zara,
                              replay_offset=(2.2, 3.8), max_steps=1500), batch_size=64, seed=0)
    env.reset()
    c = env.crowd
    assert c.tracks.num_steps == 1803  # 360.4 s (frames 0-9010 at 2.5 Hz) at 0.2 s
    assert int(c.t0.max()) <= c.tracks.num_steps - 1500 and int(c.t0.min()) >= 0
    short = tmp_path / "tracks.txt"
    _write_tracks(short)
    with caplog.at_level(logging.WARNING, logger="trl_nav.envs.crowds"):
        env = NavEnv(NavEnvConfig(map="empty", num_agents=2, agent_model="replay", replay_file=str(short),
                                  replay_offset=(5.0, 5.0)), batch_size=8, seed=0)
    assert "fewer than one episode" in caplog.text
    env.reset()
    assert int(env.crowd.t0.max()) < env.crowd.tracks.num_steps


def test_standing_robot_hits_script_among_replayed_people():
    """scripts/standing_robot_hits.py: the robot really stands (no path), and real people (zara01, replayed) walk
    into it in some episodes, each before the time limit."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("standing_robot_hits", root / "scripts" / "standing_robot_hits.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    zara = str(root / "tests" / "data" / "trajectories" / "zara1.txt")
    t_hit, path, limit = mod.hit_times("empty", {"agent_model": "replay", "num_agents": 24, "replay_file": zara,
                                                 "replay_offset": [2.2, 3.8]}, 40, 0)
    assert float(path.abs().max()) == 0.0
    hits = t_hit[t_hit.isfinite()]
    assert 0 < hits.numel() < 40 and float(hits.max()) <= limit


def test_replay_file_errors(tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("0 1 2.0\n")
    with pytest.raises(ValueError, match="4 columns"):
        load_tracks(bad, 2.5, 0.2)
    with pytest.raises(ValueError, match="not found"):
        load_tracks(tmp_path / "none.txt", 2.5, 0.2)


def test_neighbour_list_sfm_against_the_exact_pair_sum():
    """The cut-off kernel (k nearest within 4.5 m) against the exact O(P²) sum on a dense crowd state."""
    from trl_nav import make_env
    from trl_nav.sim.pedestrians import _ped_ped_forces

    env = make_env("empty_ed_70", batch_size=8, seed=0)  # 70 people on 20 x 20 m: the densest table
    td = env.reset()
    for _ in range(40):
        td["action"] = torch.zeros(8, 2)
        td = env.step(td)["next"].clone()
    c = env.base_env.crowd
    exact = _ped_ped_forces(c.pos, c.vel, c.active, SocialForceParams()).sum(2)
    near = _ped_ped_forces(c.pos, c.vel, c.active, SocialForceParams(neighbours=16)).sum(2)
    err = (near - exact).norm(dim=-1)
    # Where an agent has at most k others within the cut-off only the pairs beyond it are missing; where it
    # has more (people bunch: up to ~30 within 4.5 m here) the farthest of those are dropped too.
    d = (c.pos[:, :, None] - c.pos[:, None]).norm(dim=-1)
    pairs = c.active[:, :, None] & c.active[:, None] & ~torch.eye(c.pos.shape[1], dtype=torch.bool)
    full = (pairs & (d <= 4.5)).sum(-1) <= 16
    assert bool(full.any()) and bool((~full).any())
    assert float(err[full].max()) < 1e-3  # m/s²; median |F| is ~0.6 m/s²
    # The most bunched agent loses its farthest pairs: ~0.1 m/s² here (k = 8 loses ~6, k = 2 ~12).
    assert float(err.median()) < 1e-3 and float(err.max()) < 0.25
    every = _ped_ped_forces(c.pos, c.vel, c.active, SocialForceParams(neighbours=69, cutoff_m=1e3)).sum(2)
    assert torch.equal(every, exact)  # k >= P - 1 is the exact kernel
    crude = _ped_ped_forces(c.pos, c.vel, c.active, SocialForceParams(neighbours=2)).sum(2)
    assert float((crude - exact).norm(dim=-1).max()) > 0.25  # the tolerance above can fail


def test_component_layout_kernels_of_the_compiled_step_are_the_eager_kernels():
    """The compiled step's pedestrian kernels (x and y component tensors, which the compiler vectorises) against
    the eager ones on a real crowd state: the field-of-view-weighted pair sum (with the robot as one more source)
    and the nearest wall, to float rounding."""
    import math

    from trl_nav import make_env
    from trl_nav.sim.pedestrians import _nearest_wall, _nearest_wall_xy, _ped_forces_xy, _ped_ped_forces

    env = make_env("building2_pd_20", batch_size=8, seed=0)
    td = env.reset()
    for _ in range(30):
        td["action"] = torch.zeros(8, 2)
        td = env.step(td)["next"].clone()
    c = env.base_env.crowd
    p = SocialForceParams()
    direction, _ = c.field.direction(c.pos, c.target)
    robot = (env.base_env.pose[:, :2], torch.randn(8, 2, generator=torch.Generator().manual_seed(0)))
    on = torch.tensor([True, False] * 4)
    f_pair = _ped_ped_forces(c.pos, c.vel, c.active, p, robot, on)
    fn = f_pair.norm(dim=-1)
    dot = -(direction[:, :, None, 0] * f_pair[..., 0] + direction[:, :, None, 1] * f_pair[..., 1])
    w = torch.where(dot >= fn * math.cos(math.radians(p.fov_deg) / 2), 1.0, p.out_of_view)
    eager = (w[..., None] * f_pair).sum(2)
    xy = _ped_forces_xy(c.pos, c.vel, direction, c.active, p, robot, on)
    assert float(eager.norm(dim=-1).max()) > 0.1  # people push each other here
    assert torch.allclose(xy, eager, rtol=1e-4, atol=1e-5)
    walls = c.walls.candidates(c.pos)
    (d, cp), (d2, cp2) = _nearest_wall(c.pos, walls), _nearest_wall_xy(c.pos, walls)
    assert torch.allclose(d2, d, atol=1e-5) and torch.allclose(cp2, cp, atol=1e-5)


def test_blocked_crowd_and_lidar_steps_are_bit_identical_to_one_call():
    runs = []
    for chunk in (0, 5):  # 12 rows: blocks of 5, 5 and 2
        env = NavEnv(NavEnvConfig(map="empty", num_agents=15, sfm_chunk=chunk, lidar_chunk=chunk), batch_size=12,
                     seed=3)
        td = env.reset()
        for _ in range(10):
            td = env.step(td.set("action", torch.full((12, 2), 0.3)))["next"].clone()
        runs.append((env.crowd.pos.clone(), env.crowd.vel.clone(), td["lidar"].clone()))
    assert all(torch.equal(a, b) for a, b in zip(*runs))


def test_pair_budget_blocks_are_whole_vector_widths_and_bit_identical_to_one_call():
    from trl_nav.sim.blocks import block_rows

    assert block_rows(100, 256, 131072, 100 * 101) == 32  # a crowd of 100: 32 + 32 + 32 + 4 rows
    assert block_rows(100, 256, 131072, 35 * 36) == 64  # 96 would leave a block of 4: 64 + 36
    assert block_rows(4096, 256, 131072, 20 * 21) == 256  # small crowds keep the row cap
    assert block_rows(10, 256, 131072, 100 * 101) == 32 and block_rows(100, 0, 131072, 10) == 0
    assert block_rows(100, 5, 0, 10) == 5  # no budget: the rows alone
    runs = []
    for budget, chunk in ((0, 0), (32 * 40 * 41, 256)):  # 70 rows of 40 people: one call, then 32 + 32 + 6 rows
        env = NavEnv(NavEnvConfig(map="empty", num_agents=40, sfm_chunk=chunk, sfm_block_pairs=budget),
                     batch_size=70, seed=4)
        td = env.reset()
        for _ in range(8):
            td = env.step(td.set("action", torch.full((70, 2), 0.3)))["next"].clone()
        runs.append((env.crowd.pos.clone(), env.crowd.vel.clone(), td["lidar"].clone()))
    assert all(torch.equal(a, b) for a, b in zip(*runs))
    with pytest.raises(ValueError, match="sfm_block_pairs"):
        NavEnvConfig(sfm_block_pairs=-1)


def test_encounter_person_as_a_social_force_pedestrian_yields_to_the_robot():
    """E6 with ``crossing_model='sfm'`` (+ agents_see_robot, the spherical person-robot force): the person keeps its
    crossing velocity in free space but slows and stops outside the contact distance of a robot standing on its
    line, stepping aside where it is aimed off the robot's centre; the CVM person walks straight into contact."""
    from trl_nav.envs.scenarios import make_env

    def run(scenario, steps=60):
        env = make_env(scenario, batch_size=4, seed=0)
        base = env.base_env
        env.reset()
        crowd = base.crowd
        start = crowd.pos[:, 0].clone()
        offset = (start[:, 1] - base.pose[:, 1]).abs()
        dmin, speed_near, lateral = torch.full((4,), 1e9), torch.zeros(4), torch.zeros(4)
        for _ in range(steps):
            base.crowd.step(base.pose[:, :2], torch.zeros(4, 2), base.pose[:, 2], base.rng)  # robot stands still
            d = torch.linalg.vector_norm(crowd.pos[:, 0] - base.pose[:, :2], dim=-1)
            closer = d < dmin
            speed_near = torch.where(closer, torch.linalg.vector_norm(crowd.vel[:, 0], dim=-1), speed_near)
            dmin = torch.minimum(dmin, d)
            lateral = torch.maximum(lateral, (crowd.pos[:, 0, 1] - start[:, 1]).abs())
        return dmin, speed_near, lateral, crowd, offset

    d_cvm, v_cvm, lat_cvm, _, _ = run("encounter_frontal")
    d_sfm, v_sfm, lat_sfm, crowd, offset = run("encounter_frontal_sfm")
    assert crowd.sfm and not crowd.teleported.any()
    assert bool((v_cvm == 1.0).all()) and float(lat_cvm.max()) == 0.0  # CVM: 1 m/s on its line
    assert bool((d_sfm > 0.6).all()) and bool((d_cvm < 0.6).all()) and bool((v_sfm < 0.8).all())
    assert bool((offset > 0.1).any()) and bool((lat_sfm[offset > 0.1] > 0.5).all())  # off-centre: steps aside
    # far from the robot it walks its crossing velocity: the perpendicular person passes at 1 m/s (the spherical
    # force reaches far, B = 0.79 m: 3-4 m away it still costs the person ~1 mm/s)
    _, _, _, crowd, _ = run("encounter_perpendicular_sfm", steps=10)
    assert torch.allclose(torch.linalg.vector_norm(crowd.vel[:, 0], dim=-1), torch.ones(4), atol=5e-3)


def test_wall_guard_on_the_agents_near_walls_only_is_the_full_guard():
    """social_force_step(guard_subset=True) measures the post-step wall distance only for agents that can
    reach the guard this step: the same positions and velocities, bit for bit, with agents driven into
    walls (some blocked), free ones, inactive ones, and both wall forms (candidate tensor, sorted index)."""
    from functools import partial

    from trl_nav.sim.pedestrians import nearest_walls_sorted

    world = load_map("building2")
    index = world.segment_index(1.5)
    gen = torch.Generator().manual_seed(0)
    b, p = 16, 40
    # Positions near and away from walls: a wall end point of a random cell, moved by up to ±0.75 m.
    segs = index.candidates(torch.rand(b, p, 2, generator=gen) * torch.tensor(world.size_m))[..., 0, :]
    free = segs[..., :2] + (torch.rand(b, p, 2, generator=gen) - 0.5) * 1.5
    vel = (torch.rand(b, p, 2, generator=gen) - 0.5) * 2.4
    direction = torch.nn.functional.normalize(torch.randn(b, p, 2, generator=gen), dim=-1)
    # Every fourth agent 0.3 m in front of a wall's midpoint, walking into it at full speed: outside the
    # guard now (0.15 m), inside it after the step.
    e = segs[:, ::4, 2:] - segs[:, ::4, :2]
    normal = torch.nn.functional.normalize(torch.stack((-e[..., 1], e[..., 0]), -1), dim=-1)
    free[:, ::4] = (segs[:, ::4, :2] + segs[:, ::4, 2:]) / 2 + 0.3 * normal
    vel[:, ::4], direction[:, ::4] = -1.2 * normal, -normal
    v0 = torch.full((b, p), 1.2)
    active = torch.rand(b, p, generator=gen) > 0.1
    params = SocialForceParams()
    for walls in (index.candidates(free), partial(nearest_walls_sorted, index=index, mask=active)):
        full = social_force_step(free, vel, direction, v0, active, walls, params, 0.2)
        sub = social_force_step(free, vel, direction, v0, active, walls, params, 0.2, guard_subset=True)
        assert torch.equal(full[0], sub[0]) and torch.equal(full[1], sub[1])
        moved = (full[0] != free).any(-1)
        assert bool((active & ~moved).any()) and bool((active & moved).any())  # some blocked, some walked


@pytest.mark.parametrize("compiled", [False, True])
def test_redraw_of_the_arrived_is_drawing_for_every_agent_and_keeping_theirs(compiled):
    """``WaypointField.redraw_arrived`` (eager, and compiled: one opaque operator in the graph): only the arrived
    agents draw, and they get the targets that drawing for every agent gives them (an agent's draw depends only on
    its position and stream) — with few arrivals, many, none, and for other streams and counters (a compiled
    redraw must read them, not keep those of its first call)."""
    from trl_nav.sim.streams import stream_keys, stream_uniform

    field = WaypointField.for_map(load_map("building2"), 0.3, "cpu")
    gen = torch.Generator().manual_seed(0)
    b, p, tries = 6, 40, 8
    pos = field.targets[torch.randint(0, field.targets.shape[0], (b, p), generator=gen)] + 0.05
    target = torch.randint(0, field.targets.shape[0], (b, p), generator=gen)
    redraw = torch.compile(field.redraw_arrived, dynamic=False, fullgraph=True) if compiled else field.redraw_arrived
    few = torch.rand(b, p, generator=gen) < 0.05
    many = few.clone()
    many[2, :30] = True
    assert 0 < int(few.sum()) < int(many.sum())  # the cases are what they say
    for arrived in (few, many, torch.zeros(b, p, dtype=torch.bool), few):
        stream, redraws = stream_keys((b, p), gen), torch.randint(0, 5, (b, p), generator=gen)
        u = stream_uniform(stream, redraws, tries)
        dense = torch.where(arrived, field.draw_targets(pos, tries=tries, u=u), target)
        got = redraw(pos, target, arrived, stream, redraws, tries)
        assert torch.equal(got, dense)
        assert torch.equal(got[~arrived], target[~arrived])
        assert not arrived.any() or bool((got != target)[arrived].any())  # new targets were drawn
    with pytest.raises(RuntimeError, match="no live WaypointField with handle -1"):
        torch.ops.trl_nav.redraw_arrived(-1, pos, target, few, stream, redraws, tries)
