"""Paper transforms: SPEC §4.1 magnitudes, APP geometry, and the shared transform contract (STYLE §7)."""

import math

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import Compose, TransformedEnv
from torchrl.envs.utils import check_env_specs

from trl_nav import make_env
from trl_nav.sim.lidar import beam_angles
from trl_nav.transforms import PedestrianPropagation, SocialForceDelta, collision_prediction_force
from trl_nav.transforms.pedestrian_propagation import app_circles


def _head_on(dist):
    # Robot at 1 m/s (+x), person ahead at 1 m/s toward it: relative velocity -2 m/s.
    return collision_prediction_force(torch.tensor([[[dist, 0.0]]]), torch.tensor([[[-2.0, 0.0]]]),
                                      torch.tensor([[True]]), torch.tensor([1.0]))


@pytest.mark.parametrize("dist, expected", [(4.0, 0.126), (1.0, 0.505), (0.4, 1.26)])
def test_cp_force_magnitudes_of_spec_4_1(dist, expected):
    f = _head_on(dist)
    assert float(f.norm()) == pytest.approx(expected, rel=3e-3)  # SPEC rounds to 3 digits
    assert float(f[0, 0]) < 0  # pushes the robot back, away from the person


def test_cp_force_properties():
    # At rest the force vanishes (faithful); the 'relative' variant still reacts.
    args = (torch.tensor([[[2.0, 0.0]]]), torch.tensor([[[-1.0, 0.0]]]), torch.tensor([[True]]), torch.tensor([0.0]))
    assert float(collision_prediction_force(*args).norm()) == 0.0
    assert float(collision_prediction_force(*args, speed_source="relative").norm()) > 0
    # Receding and behind-the-robot agents produce nothing; masked agents neither.
    assert float(collision_prediction_force(torch.tensor([[[2.0, 0.0]]]), torch.tensor([[[1.0, 0.0]]]),
                                            torch.tensor([[True]]), torch.tensor([1.0])).norm()) == 0.0
    assert float(collision_prediction_force(torch.tensor([[[-2.0, 0.0]]]), torch.tensor([[[3.0, 0.0]]]),
                                            torch.tensor([[True]]), torch.tensor([1.0])).norm()) == 0.0
    assert float(collision_prediction_force(torch.tensor([[[2.0, 0.0]]]), torch.tensor([[[-2.0, 0.0]]]),
                                            torch.tensor([[False]]), torch.tensor([1.0])).norm()) == 0.0
    # cp_sector "all": a person closing in from behind and to the side counts too (forward and to the other side,
    # discounted by the anisotropy weight); "ahead" (default) ignores them.
    behind = (torch.tensor([[[-1.0, 1.0]]]), torch.tensor([[[1.5, -1.5]]]), torch.tensor([[True]]), torch.tensor([1.0]))
    assert float(collision_prediction_force(*behind).norm()) == 0.0
    f = collision_prediction_force(*behind, cp_sector="all")
    assert float(f[0, 1]) < 0 and float(f.norm()) > 0
    with pytest.raises(ValueError, match="cp_sector"):
        collision_prediction_force(*behind, cp_sector="rear")
    # Nobody tracked (no agent columns at all): no force, for every row.
    none = collision_prediction_force(torch.zeros(3, 0, 2), torch.zeros(3, 0, 2), torch.zeros(3, 0, dtype=torch.bool),
                                      torch.ones(3))
    assert none.shape == (3, 2) and not none.any()
    # A person crossing from the left pushes the robot to the right (negative lateral force).
    f = collision_prediction_force(torch.tensor([[[2.0, 1.0]]]), torch.tensor([[[-1.0, -0.5]]]),
                                   torch.tensor([[True]]), torch.tensor([1.0]))
    assert float(f[0, 1]) < 0


def test_sfm_delta_clips_and_keeps_the_raw_action():
    t = SocialForceDelta(conversion="no_dt")
    td = TensorDict({"action": torch.tensor([[0.9, 0.95]]), "robot_vel": torch.tensor([[1.0, 0.0]]),
                     "agents": TensorDict({"rel_pos": torch.tensor([[[0.7, 0.1]]]),
                                           "rel_vel": torch.tensor([[[-2.0, 0.0]]]),
                                           "mask": torch.tensor([[True]])}, batch_size=[1])}, batch_size=[1])
    out = t.inv(td.clone())
    assert (out["action"] >= torch.tensor([-0.2, -1.0])).all() and (out["action"] <= 1.0).all()
    assert float(out["action"][0, 0]) < 0.9
    env = TransformedEnv(make_env("empty_ed_35", batch_size=2, num_agents=10), SocialForceDelta())
    td = env.reset()
    td["action"] = torch.tensor([[0.5, 0.0], [0.5, 0.0]])
    nxt = env.step(td)
    assert torch.equal(nxt["action"], torch.tensor([[0.5, 0.0], [0.5, 0.0]]))  # the policy's raw action
    assert "robot_vel" in nxt["next"].keys()  # the executed command


def test_app_circles_geometry_and_removal():
    angles = beam_angles()
    lidar = torch.full((1, 64), 5.0)
    lidar[0, 31:33] = 2.7  # the agent's disc at 3 m straight ahead returns on the central beams
    rel_pos = torch.tensor([[[3.0, 0.0]]])
    rel_vel = torch.tensor([[[-1.0, 1.0]]])  # robot at rest: agent moves at (−1, 1) m/s
    c = app_circles(rel_pos, rel_vel, torch.tensor([[True]]), torch.tensor([0.0]), lidar, angles)
    assert c.shape == (1, 4, 3)
    k5 = c[0, 0]
    assert torch.allclose(k5[:2], torch.tensor([2.0, 1.0])) and float(k5[2]) == pytest.approx(0.35)
    assert float(c[0, 3, 2]) == pytest.approx(0.5)
    # Heading straight at the robot: circle k = 15 would touch it, so k = 15 and 20 are removed.
    c = app_circles(torch.tensor([[[3.0, 0.0]]]), torch.tensor([[[-1.0, 0.0]]]), torch.tensor([[True]]),
                    torch.tensor([0.0]), lidar, angles)
    assert c[0, :, 2].tolist() == pytest.approx([0.35, 0.40, 0.0, 0.0])
    # Not detected (no beam return from the disc) → no circles.
    c = app_circles(rel_pos, rel_vel, torch.tensor([[True]]), torch.tensor([0.0]), torch.full((1, 64), 5.0),
                    angles)
    assert float(c[..., 2].abs().sum()) == 0.0


def test_app_inserts_virtual_obstacles_only():
    t = PedestrianPropagation()
    lidar = torch.full((1, 64), 5.0)
    lidar[0, 31:33] = 2.7
    td = TensorDict({"lidar": lidar.clone(), "robot_vel": torch.zeros(1, 2),
                     "agents": TensorDict({"rel_pos": torch.tensor([[[3.0, 0.0]]]),
                                           "rel_vel": torch.tensor([[[-1.0, 1.0]]]),
                                           "mask": torch.tensor([[True]])}, batch_size=[1])}, batch_size=[1])
    out = t(td)
    assert torch.equal(out["lidar_real"], lidar)
    assert (out["lidar"] <= lidar).all() and (out["lidar"] < lidar).any()
    bearing = math.atan2(1.0, 2.0)  # circle k = 5 at (2, 1)
    beam = int(torch.argmin((beam_angles() - bearing).abs()))
    assert float(out["lidar"][0, beam]) == pytest.approx(math.hypot(2, 1) - 0.35, abs=0.05)


def test_app_noise_gate_stands_down_only_on_a_noisy_scan():
    """max_noise_m: two rows with the same tracked person 3 m ahead; row 0's scan is clean (walls 2 m away on 48
    beams), row 1's the same with σ 0.8 m noise. The gate at 0.3 m keeps row 0's circles exactly and draws
    none in row 1, where the policy then sees the real scan; without the gate both rows get circles."""
    g = torch.Generator().manual_seed(0)
    clean = torch.full((64,), 5.0)
    clean[:24], clean[40:] = 2.0, 2.0
    clean[30:34] = 2.7  # the person's disc on the central beams
    noisy = (clean + 0.8 * torch.randn(64, generator=g) * (clean < 5.0)).clamp(0.0, 5.0)
    noisy[30:34] = clean[30:34]  # the person still returns where its disc is (the detection test passes)
    lidar = torch.stack((clean, noisy))
    args = (torch.tensor([[[3.0, 0.0]]] * 2), torch.tensor([[[-1.0, 1.0]]] * 2), torch.tensor([[True]] * 2),
            torch.zeros(2), lidar, beam_angles())
    ungated, gated = app_circles(*args), app_circles(*args, max_noise_m=0.3)
    assert (ungated[:, :, 2] > 0).any(-1).all()
    assert torch.equal(gated[0], ungated[0]) and float(gated[1, :, 2].abs().sum()) == 0.0
    td = TensorDict({"lidar": lidar.clone(), "robot_vel": torch.zeros(2, 2),
                     "agents": TensorDict({"rel_pos": args[0], "rel_vel": args[1], "mask": args[2]}, batch_size=[2])},
                    batch_size=[2])
    out = PedestrianPropagation(max_noise_m=0.3)(td)
    assert torch.equal(out["lidar"][1], lidar[1]) and (out["lidar"][0] < lidar[0]).any()
    with pytest.raises(ValueError, match="max_noise_m"):
        PedestrianPropagation(max_noise_m=float("nan"))


TRANSFORMS = {"sfm_delta": lambda: SocialForceDelta(), "app": lambda: PedestrianPropagation()}


@pytest.mark.parametrize("name", sorted(TRANSFORMS))
def test_transform_contract(name):
    base = make_env("empty_ed_35", batch_size=3, seed=0, num_agents=12)
    t = TRANSFORMS[name]()
    env = TransformedEnv(base, Compose(t))  # inside Compose, batched
    check_env_specs(env)
    td = env.reset()
    td = env.rand_step(td)
    td = td["next"]
    td["_reset"] = torch.tensor([[True], [False], [False]])
    out = env.reset(td)  # partial reset (stateless transforms: only the env rows change)
    assert out.batch_size == torch.Size([3])
    sd = t.state_dict()
    t2 = TRANSFORMS[name]()
    t2.load_state_dict(sd)
    assert all(torch.equal(sd[k], t2.state_dict()[k]) for k in sd)


def test_anticipative_turn_overrides_a_colliding_command_and_resets_per_row():
    from trl_nav.transforms import AnticipativeTurn

    at = AnticipativeTurn(seed=0)
    lidar = torch.full((2, 64), 5.0)
    lidar[0, 28:36] = 0.45  # a wall 0.45 m ahead of row 0
    td = TensorDict({"lidar": lidar, "robot_vel": torch.zeros(2, 2), "action": torch.tensor([[0.8, 0.0]] * 2)},
                    batch_size=[2])
    out = at.inv(td.clone())
    assert out["action"][0, 0] == 0.0 and abs(float(out["action"][0, 1])) >= 0.5  # turning in place
    assert torch.equal(out["action"][1], torch.tensor([0.8, 0.0]))  # free row untouched
    w = float(out["action"][0, 1])
    for _ in range(3):
        out = at.inv(td.clone())
        assert float(out["action"][0, 1]) == w  # one turn rate for the 4 turn steps
    assert at.phase.tolist() == [5, 0]
    # Partial reset of row 0 clears its sequence only.
    reset_td = TensorDict({"_reset": torch.tensor([[True], [False]])}, batch_size=[2])
    at._reset(reset_td, TensorDict({}, batch_size=[2]))
    assert at.phase.tolist() == [0, 0]


def test_anticipative_turn_robustness_options():
    """min_points: an isolated return in the swept disc does not fire AT, a wall (many returns) does;
    confirm_steps: the first threatened step stands still, the second starts the turn."""
    from trl_nav.transforms import AnticipativeTurn

    lidar = torch.full((2, 64), 5.0)
    lidar[0, 32] = 0.2  # one spurious short return ahead of row 0
    lidar[1, 28:36] = 0.45  # a wall 0.45 m ahead of row 1
    td = TensorDict({"lidar": lidar, "robot_vel": torch.zeros(2, 2), "action": torch.tensor([[0.8, 0.3]] * 2)},
                    batch_size=[2])
    literal = AnticipativeTurn(seed=0).inv(td.clone())["action"]
    assert literal[0, 0] == 0.0 and literal[1, 0] == 0.0  # the literal rule fires on both
    robust = AnticipativeTurn(seed=0, min_points=3).inv(td.clone())["action"]
    assert torch.equal(robust[0], torch.tensor([0.8, 0.3])) and robust[1, 0] == 0.0
    at = AnticipativeTurn(seed=0, confirm_steps=2)
    first = at.inv(td.clone())["action"]
    assert torch.equal(first, torch.tensor([[0.0, 0.3]] * 2)) and at.phase.tolist() == [0, 0]  # stand, confirm
    second = at.inv(td.clone())["action"]
    assert at.phase.tolist() == [2, 2] and abs(float(second[0, 1])) >= 0.5  # confirmed: the turn runs
    with pytest.raises(ValueError, match="min_points and confirm_steps"):
        AnticipativeTurn(min_points=0)


def test_scan_noise_estimates_sigma_and_the_gate_stands_at_down_on_a_noisy_scan():
    """scan_noise recovers σ from one scan (a wall 2 m away on every beam; 0 without returns), and AT with
    max_noise_m starts no turn where the scan is noisier than that, while the same wall ahead fires it on a
    clean scan."""
    from trl_nav.sim.geometry import scan_noise
    from trl_nav.transforms import AnticipativeTurn

    g = torch.Generator().manual_seed(0)
    for sigma in (0.1, 0.4, 0.8):
        est = scan_noise((2.0 + sigma * torch.randn(200, 64, generator=g)).clamp(0.0, 4.99), 5.0)
        assert abs(float(est.mean()) - sigma) < 0.1 * sigma
    assert torch.equal(scan_noise(torch.full((1, 64), 5.0), 5.0), torch.zeros(1))
    lidar = torch.full((2, 64), 1.5)
    lidar[:, 28:36] = 0.45  # a wall 0.45 m ahead of both rows
    lidar[1] += 0.6 * torch.randn(64, generator=g)  # row 1's scan is very noisy
    lidar = lidar.clamp(0.05, 5.0)
    td = TensorDict({"lidar": lidar, "robot_vel": torch.zeros(2, 2), "action": torch.tensor([[0.8, 0.0]] * 2)},
                    batch_size=[2])
    plain = AnticipativeTurn(seed=0).inv(td.clone())["action"]
    assert plain[0, 0] == 0.0 and plain[1, 0] == 0.0
    gated = AnticipativeTurn(seed=0, max_noise_m=0.3).inv(td.clone())["action"]
    assert gated[0, 0] == 0.0 and torch.equal(gated[1], torch.tensor([0.8, 0.0]))  # stood down on row 1 only
    with pytest.raises(ValueError, match="max_noise_m"):
        AnticipativeTurn(max_noise_m=-0.1)


def test_strategy_builder_validates_order_and_combination():
    from trl_nav.transforms.strategy import build_strategy, validate_strategy, with_strategy

    assert validate_strategy(["app", "sfm_delta", "at"]) == ["app", "sfm_delta", "at"]
    with pytest.raises(ValueError, match="AT overrides the hybrid action"):
        validate_strategy(["at", "sfm_delta"])
    with pytest.raises(ValueError, match="add sfm_delta"):
        validate_strategy(["app"])
    with pytest.raises(ValueError, match="unknown transform"):
        validate_strategy(["sfm_delta", "teleport"])
    with pytest.raises(ValueError, match="twice"):
        validate_strategy(["sfm_delta", "sfm_delta"])
    assert validate_strategy(["track_memory", "app", "sfm_delta"]) == ["track_memory", "app", "sfm_delta"]
    with pytest.raises(ValueError, match="track_memory completes the tracker's report"):
        validate_strategy(["app", "track_memory", "sfm_delta"])
    with pytest.raises(ValueError, match="without sfm_delta nothing reads them"):
        validate_strategy(["track_memory"])
    assert validate_strategy(["track_memory", "app"], planner=True) == ["track_memory", "app"]
    with pytest.raises(ValueError, match="before it"):
        validate_strategy(["track_memory"], planner=True)
    c = build_strategy(["app", "sfm_delta", "at"])
    assert [type(t).__name__ for t in c] == ["PedestrianPropagation", "AnticipativeTurn", "SocialForceDelta"]
    env = with_strategy(make_env("empty_ed_35", batch_size=2, num_agents=8), "app_at")
    check_env_specs(env)


def test_at_contract_on_env():
    from trl_nav.transforms import AnticipativeTurn

    t = AnticipativeTurn()
    env = TransformedEnv(make_env("train", batch_size=3, seed=0), Compose(t))
    check_env_specs(env)
    td = env.rollout(20, break_when_any_done=False)
    assert td.batch_size[0] == 3
    sd = t.state_dict()
    t2 = AnticipativeTurn()
    t2.load_state_dict(sd)
    assert torch.equal(t2.phase, t.phase)


def test_lidar_tracker_follows_a_walking_person():
    from trl_nav.envs.config import NavEnvConfig
    from trl_nav.envs.nav_env import NavEnv
    from trl_nav.transforms.trackers import LidarTracker

    env = NavEnv(NavEnvConfig(map="empty", num_agents=1, agent_model="cvm"), batch_size=1, seed=0)
    env.reset()
    env.pose[:] = torch.tensor([[5.0, 10.0, 0.0]])
    env.crowd.pos[:] = torch.tensor([[[8.0, 8.0]]])
    env.crowd.vel[:] = torch.tensor([[[0.0, 1.0]]])  # crossing left at 1 m/s, 3 m ahead
    tracker = LidarTracker()
    td = None
    for _ in range(15):
        td = env._step(TensorDict({"action": torch.zeros(1, 2)}, batch_size=[1]))
        gt = td["agents"].clone()
        td = tracker(td)
    est = td["agents"]
    assert bool(est["mask"].any())
    k = int(est["mask"][0].float().argmax())
    assert float((est["rel_pos"][0, k] - gt["rel_pos"][0, 0]).norm()) < 0.15
    assert float((est["rel_vel"][0, k] - gt["rel_vel"][0, 0]).norm()) < 0.25


def _static_person_scans(sigma: float, steps: int, seed: int = 0) -> torch.Tensor:
    """``(steps, 1, 64)`` noisy scans of a still robot: a wall 3 m away on beams 0-19, a person-sized arc at 2 m
    on beams 30-34 (the 220° layout: ~0.6 m wide), max range elsewhere; Gaussian range noise σ on the returns."""
    g = torch.Generator().manual_seed(seed)
    clean = torch.full((64,), 5.0)
    clean[:20], clean[30:35] = 3.0, 2.0
    ret = clean < 5.0
    noisy = clean + sigma * torch.randn(steps, 1, 64, generator=g) * ret
    return noisy.clamp(0.0, 5.0)


def test_lidar_tracker_scan_noise_weight_is_the_kalman_r_of_the_scans_noise():
    """With scan_noise_weight w, each step's measurement noise is meas_std² + w·σ̂² (σ̂ the scan's own estimate):
    a tracker with w = 1 evolves exactly as one with that R fixed, on scans whose σ̂ is the same every step."""
    from trl_nav.sim.geometry import scan_noise
    from trl_nav.sim.people_tracking import TrackerCore

    scans = _static_person_scans(0.1, 1)[0]
    sig = float(scan_noise(scans, 5.0)[0])
    assert 0.02 < sig < 0.4
    a = TrackerCore(scan_noise_weight=1.0)
    b = TrackerCore(meas_std=(0.1 ** 2 + sig ** 2) ** 0.5)
    still = torch.zeros(1, 2)
    for _ in range(8):  # the same scan each step: the same σ̂
        out_a, out_b = a.update(scans, still), b.update(scans, still)
    assert bool(out_a[2].any())
    for x, y in zip(out_a, out_b):
        assert torch.allclose(x, y, atol=1e-6)
    with pytest.raises(ValueError, match="scan_noise_weight"):
        TrackerCore(scan_noise_weight=-1.0)


def test_lidar_tracker_weighs_detections_by_the_scan_noise_under_heavy_noise():
    """A person standing still 2 m ahead of a still robot, σ_lidar 0.3 m: with the fixed R the cluster centre's
    jitter becomes velocity; weighing each detection by the scan's own noise (w = 1) keeps the estimate near 0."""
    from trl_nav.sim.people_tracking import TrackerCore

    scans = _static_person_scans(0.3, 60)
    speeds = {}
    for w in (0.0, 1.0):
        core, still, sp = TrackerCore(scan_noise_weight=w), torch.zeros(1, 2), []
        for t in range(60):
            _, rel_vel, mask = core.update(scans[t], still)
            near = mask[0] & (torch.linalg.vector_norm(core.x[0, :, :2] - torch.tensor([2.0, 0.0]), dim=-1) < 0.6)
            sp += torch.linalg.vector_norm(rel_vel[0][near], dim=-1).tolist()
        assert len(sp) > 20  # the person is tracked either way
        speeds[w] = sum(sp) / len(sp)
    assert speeds[1.0] < 0.6 * speeds[0.0]


def test_foreground_clusters_keep_a_person_before_a_wall_and_drop_a_slanted_wall():
    """cluster_scan(foreground_m): a person 2 m ahead of a wall 4 m away stands out and is kept; the pieces a wall
    seen at a slant breaks into (pairs of returns, each nearer than the next) are person-sized clusters without the
    test and dropped with it; the slant's nearest end, with nothing before it, stays (as a wall end does); two people
    side by side, one nearer, both stay."""
    from trl_nav.sim.people_tracking import TrackerCore, cluster_scan

    angles = beam_angles(64, 220.0)
    r = torch.full((1, 64), 4.0)
    r[0, 30:33] = 2.0  # the person
    r[0, :10] = 5.0  # no return (range_max 5) before the slanted wall
    for k in range(5):  # the slanted wall: pairs 0.05 m apart, 0.4 m between pairs
        r[0, 10 + 2 * k: 12 + 2 * k] = torch.tensor([2.0, 2.05]) + 0.4 * k
    person = 2.0 * torch.stack((torch.cos(angles[31]), torch.sin(angles[31])))

    plain = cluster_scan(r, angles, 5.0)
    fg = cluster_scan(r, angles, 5.0, foreground_m=0.15)
    assert torch.equal(plain[0], fg[0])  # the same clusters in the same slots; only which are valid differs

    def slot(xy):  # the valid cluster of the plain scan nearest to a point
        d = torch.linalg.vector_norm(plain[0][0] - xy, dim=-1)
        return int(torch.where(plain[1][0], d, torch.inf).argmin())

    def beam_xy(j, rng):
        return rng * torch.stack((torch.cos(angles[j]), torch.sin(angles[j])))

    assert fg[1][0, slot(person)]
    for k in (1, 2, 3):  # the middle pairs
        assert not fg[1][0, slot(beam_xy(10 + 2 * k, 2.0 + 0.4 * k))]
    assert fg[1][0, slot(beam_xy(10, 2.0))]  # the slant's nearest end
    assert int(fg[1].sum()) < int(plain[1].sum())
    # Two people side by side in the open, one nearer (beams 40-42 at 2.0 m, 43-45 at 1.6 m; nothing within range
    # before them, the wall at 4 m after): both stay (the farther one has open space beside it, the nearer one stands
    # off the line from the farther one to the wall).
    r[0, 36:40], r[0, 40:43], r[0, 43:46] = 5.0, 2.0, 1.6
    plain, fg = cluster_scan(r, angles, 5.0), cluster_scan(r, angles, 5.0, foreground_m=0.15)
    assert fg[1][0, slot(beam_xy(41, 2.0))] and fg[1][0, slot(beam_xy(44, 1.6))]
    with pytest.raises(ValueError, match="foreground_m"):
        TrackerCore(foreground_m=-0.1)


def test_tracker_options_reach_the_lidar_tracker_and_the_layout_stays_the_envs():
    from trl_nav.transforms.strategy import make_tracker, with_strategy
    from trl_nav.transforms.trackers import LidarTracker

    env = make_env("empty_ed_35", batch_size=2, num_agents=5)
    wrapped = with_strategy(env, "hybrid", tracker="lidar",
                            lidar_tracker={"scan_noise_weight": 1.0, "confirm_hits": 3})
    (trk,) = [t for t in wrapped.transform if isinstance(t, LidarTracker)]
    assert trk.core.scan_noise_weight == 1.0 and trk.core.confirm_hits == 3
    assert trk.core.k == env.cfg.max_tracked  # the layout from the env
    assert make_tracker("gt", env, scan_noise_weight=1.0) is None  # ground truth: no tracker, no options
    with pytest.raises(ValueError, match=r"\['num_beams'\] come from the env"):
        make_tracker("lidar", env, num_beams=32)


def test_noisy_tracker_and_tracker_contract():
    from trl_nav.transforms.trackers import LidarTracker, NoisyTracker

    env = TransformedEnv(make_env("empty_ed_35", batch_size=2, num_agents=10), NoisyTracker(dropout=1.0))
    assert not env.reset()["agents", "mask"].any()
    for t in (NoisyTracker(), LidarTracker()):
        env = TransformedEnv(make_env("empty_ed_35", batch_size=3, seed=1, num_agents=10), Compose(t))
        check_env_specs(env)
        td = env.rollout(10, break_when_any_done=False)
        assert td["agents", "mask"].shape == (3, 10, 10)
    sd = t.state_dict()
    t2 = LidarTracker()
    t2.load_state_dict(sd)
    assert torch.equal(t2.core.x, t.core.x)


def test_arp_rolls_the_policy_and_executes_the_min_distance_action():
    from tensordict.nn import TensorDictModule

    from trl_nav.transforms.robot_pedestrian_propagation import RobotPedestrianPropagation, local_map
    from trl_nav.transforms.strategy import build_strategy

    class Straight(torch.nn.Module):  # drives straight; turns left once something is within 1.5 m ahead
        def forward(self, lidar, goal):
            near = lidar[:, 28:36].amin(-1) < 1.5
            return torch.stack((torch.full_like(near, 0.8, dtype=torch.float32), near.float() * 0.9), -1)

    policy = TensorDictModule(Straight(), in_keys=["lidar", "goal"], out_keys=["action"])
    arp = RobotPedestrianPropagation(policy, horizon=20)
    lidar = torch.full((2, 64), 5.0)
    lidar[0, 20:44] = 3.0  # row 0: a wall-like arc 3 m ahead
    td = TensorDict({"lidar": lidar, "goal": torch.tensor([[8.0, 0.0], [8.0, 0.0]]),
                     "robot_vel": torch.tensor([[0.8, 0.0], [0.8, 0.0]]), "action": torch.tensor([[0.8, 0.0]] * 2),
                     "agents": TensorDict({"rel_pos": torch.zeros(2, 1, 2), "rel_vel": torch.zeros(2, 1, 2),
                                           "mask": torch.zeros(2, 1, dtype=torch.bool)}, batch_size=[2])},
                    batch_size=[2])
    out = arp.inv(td.clone())
    assert int(arp.last_k[0]) > 0  # the closest approach to the wall happens later in the roll-out
    assert float(out["action"][0, 1]) == pytest.approx(0.9)  # ... when the policy was already turning
    assert int(arp.last_k[1]) == 0 and torch.equal(out["action"][1], torch.tensor([0.8, 0.0]))
    segs, discs = local_map(lidar, beam_angles(), 5.0, torch.zeros(2, 1, 2), torch.zeros(2, 1, dtype=torch.bool))
    assert (segs[0, :, 0] < 1e5).sum() == 23 and (segs[1, :, 0] < 1e5).sum() == 0
    with pytest.raises(ValueError, match="pass policy"):
        build_strategy(["sfm_delta", "arp"])


def _dodge_policy():
    """A policy that drives straight at 0.8 m/s and turns left at 0.9 rad/s once anything is within 1 m."""
    from tensordict.nn import TensorDictModule

    class Dodge(torch.nn.Module):
        def forward(self, lidar, goal):
            near = lidar.amin(-1) < 1.0
            return torch.stack((torch.full_like(near, 0.8, dtype=torch.float32), near.float() * 0.9), -1)

    return TensorDictModule(Dodge(), in_keys=["lidar", "goal"], out_keys=["action"])


def test_gated_arp_overrides_below_its_margin_and_with_margin_0_only_on_a_predicted_collision():
    from trl_nav.transforms.robot_pedestrian_propagation import RobotPedestrianPropagation

    policy = _dodge_policy()
    # A person walking at the robot, 3 m ahead: row 0 (the person 0.4 m to the right) dodges it at a clearance between
    # R_r and R_r + 0.3 m (a near miss); row 1 (0.3 m to the left) turns into it (a predicted collision).
    hybrid = torch.tensor([[0.8, 0.0]] * 2)
    agents = TensorDict({"rel_pos": torch.tensor([[[3.0, -0.4]], [[3.0, 0.3]]]),
                         "rel_vel": torch.tensor([[[-0.8, 0.0]]] * 2), "mask": torch.ones(2, 1, dtype=torch.bool)},
                        batch_size=[2])
    td = TensorDict({"lidar": torch.full((2, 64), 5.0), "goal": torch.tensor([[8.0, 0.0]] * 2),
                     "robot_vel": hybrid.clone(), "action": hybrid.clone(), "agents": agents}, batch_size=[2])
    overridden = {}
    for margin in (0.0, 0.3):
        arp = RobotPedestrianPropagation(policy, gated=True, gate_margin=margin, min_over="moving_only")
        overridden[margin] = [not torch.equal(a, h) for a, h in zip(arp.inv(td.clone())["action"], hybrid)]
    assert overridden == {0.0: [False, True], 0.3: [True, True]}
    with pytest.raises(ValueError, match="gate_margin"):
        RobotPedestrianPropagation(policy, gated=True, gate_margin=-0.1)


def test_arp_stands_down_on_a_scan_noisier_than_max_noise_m_on_both_paths():
    from trl_nav.sim.device import no_host_syncs
    from trl_nav.sim.geometry import scan_noise
    from trl_nav.transforms.robot_pedestrian_propagation import RobotPedestrianPropagation

    policy = _dodge_policy()
    lidar = torch.full((2, 64), 4.0)  # a wall 4 m around; row 1 seen through 0.8 m of noise
    lidar[1] = (4.0 + 0.8 * torch.randn(64, generator=torch.Generator().manual_seed(0))).clamp(0.5, 4.99)
    assert float(scan_noise(lidar, 5.0)[0]) < 0.3 < float(scan_noise(lidar, 5.0)[1])
    hybrid = torch.tensor([[0.8, 0.0]] * 2)
    agents = TensorDict({"rel_pos": torch.tensor([[[3.0, 0.3]]] * 2), "rel_vel": torch.tensor([[[-0.8, 0.0]]] * 2),
                         "mask": torch.ones(2, 1, dtype=torch.bool)}, batch_size=[2])  # a collision course
    td = TensorDict({"lidar": lidar, "goal": torch.tensor([[8.0, 0.0]] * 2), "robot_vel": hybrid.clone(),
                     "action": hybrid.clone(), "agents": agents}, batch_size=[2])
    for gate, overridden in ((0.0, [True, True]), (0.3, [True, False])):
        arp = RobotPedestrianPropagation(policy, gated=True, gate_margin=0.0, min_over="moving_only", max_noise_m=gate)
        sparse = arp.inv(td.clone())["action"]
        with no_host_syncs():  # the accelerator's path: every row rolled out, the noisy ones stand down after
            dense = arp.inv(td.clone())["action"]
        assert torch.equal(sparse, dense)
        assert [not torch.equal(a, h) for a, h in zip(sparse, hybrid)] == overridden
    with pytest.raises(ValueError, match="max_noise_m"):
        RobotPedestrianPropagation(policy, max_noise_m=-1.0)


def test_gated_arp_over_people_rolls_out_only_the_rows_that_track_someone(monkeypatch):
    from trl_nav.transforms.robot_pedestrian_propagation import RobotPedestrianPropagation, arp_version

    env = make_env("empty_ed_35", batch_size=6, seed=3)
    td = env.reset()
    assert td["agents", "mask"][1:].any(-1).all()  # 35 people: the robots of rows 1-5 see someone
    td["agents", "mask"][:3] = False  # rows 0-2 track nobody
    td["action"] = torch.tensor([[0.8, 0.3]] * 6)
    seen = []
    arp = RobotPedestrianPropagation(_contract_policy(), gated=True, gate_margin=0.3, min_over="moving_only")
    choose = arp._choose
    monkeypatch.setattr(arp, "_choose", lambda t: (seen.append(t.batch_size[0]), choose(t))[1])
    out = arp.inv(td.clone())["action"]
    assert seen == [3]  # only the rows with people were rolled out
    assert torch.equal(out[:3], td["action"][:3])  # the others keep the hybrid action
    full = choose(td.clone())[0]  # the same ARP rolling out every row
    assert torch.allclose(out[3:], full[3:], atol=1e-5)
    assert arp_version(gated=True, min_over="moving_only") != arp_version(gated=True)


def test_arp_contract_on_env():
    from trl_nav.models import make_actor
    from trl_nav.transforms.strategy import with_strategy

    torch.manual_seed(0)
    actor = make_actor()
    env = with_strategy(make_env("empty_ed_35", batch_size=3, seed=0, num_agents=8), "arp", policy=actor)
    check_env_specs(env)
    td = env.reset()
    with torch.no_grad():
        td = env.step(actor(td))
    assert td["next", "robot_vel"].shape == (3, 2)
    nxt = td["next"].clone()
    nxt["_reset"] = torch.tensor([[True], [False], [False]])
    assert env.reset(nxt).batch_size == torch.Size([3])
    arp = [t for t in env.transform if type(t).__name__ == "RobotPedestrianPropagation"][0]
    assert arp.last_k.shape == (3,)
    from trl_nav.transforms.robot_pedestrian_propagation import RobotPedestrianPropagation

    t2 = RobotPedestrianPropagation(make_actor())
    t2.load_state_dict(arp.state_dict())  # the policy it rolls out is part of its state
    assert all(torch.equal(a, b) for a, b in zip(t2.policy.parameters(), actor.parameters()))


def test_arp_local_map_compaction_changes_no_action(monkeypatch):
    """Dropping the absent padding of the local map (speed) gives bit-identical ARP actions."""
    import trl_nav.transforms.robot_pedestrian_propagation as arp_mod
    from trl_nav.models import make_actor
    from trl_nav.transforms.strategy import with_strategy

    def run():
        torch.manual_seed(0)
        actor = make_actor()
        env = with_strategy(make_env("building2_pd_20", batch_size=6, seed=4, num_agents=8), "arp", policy=actor)
        td, acts = env.reset(), []
        with torch.no_grad():
            for _ in range(6):
                td = env.step(actor(td))
                acts.append(td["next", "truth", "robot_pose"].clone())  # follows the executed actions
                td = td["next"]
        return torch.stack(acts)

    fast = run()
    monkeypatch.setattr(arp_mod, "_compact", lambda x, keep, min_columns=1: x)
    assert torch.equal(fast, run())


def test_arp_roll_out_on_tensors_is_the_tensordict_roll_out():
    """ARP calls a plain (lidar, goal) actor's network and the SFM delta on tensors in its roll-out: the same
    executed actions, bit for bit, as through TensorDicts (the generic path), with the obstacle term on."""
    from tensordict.nn import TensorDictModule

    import trl_nav.transforms.robot_pedestrian_propagation as arp_mod
    from trl_nav.models import make_actor
    from trl_nav.transforms.strategy import with_strategy

    def run(direct: bool):
        torch.manual_seed(0)
        actor = make_actor()
        policy = actor if direct else TensorDictModule(lambda goal, lidar: actor.module(lidar, goal),
                                                       in_keys=["goal", "lidar"], out_keys=["action"])
        env = with_strategy(make_env("building2_pd_20", batch_size=6, seed=4, num_agents=8), "arp", policy=policy,
                            sfm_delta={"obstacle_a": 8.0, "obstacle_b": 0.4, "obstacle_d_max": 1.0})
        arp = next(t for t in env.transform if isinstance(t, arp_mod.RobotPedestrianPropagation))
        assert arp._direct is direct
        td, poses = env.reset(), []
        with torch.no_grad():
            for _ in range(6):
                td = env.step(actor(td))
                poses.append(td["next", "truth", "robot_pose"].clone())
                td = td["next"]
        return torch.stack(poses)

    assert torch.equal(run(True), run(False))


def test_arp_rolls_out_only_the_live_rows_and_their_actions_are_unchanged():
    """With ``episode_live`` in its input ARP rolls out only the live rows: their actions are those of the whole
    batch's roll-out up to float rounding (the vectorised kernels round a tensor's tail elements differently);
    the other rows keep the input action, and no live row means no roll-out."""
    import trl_nav.transforms.robot_pedestrian_propagation as arp_mod
    from trl_nav.envs.episodes import LIVE_KEY
    from trl_nav.train.policy import load_actor
    from trl_nav.transforms.strategy import with_strategy

    actor = load_actor("checkpoints/op_ddpg.pt")[0]
    env = with_strategy(make_env("building2_pd_20", batch_size=12, seed=4), "arp", policy=actor,
                        sfm_delta={"obstacle_a": 8.0, "obstacle_b": 0.4, "obstacle_d_max": 1.0})
    arp = next(t for t in env.transform if isinstance(t, arp_mod.RobotPedestrianPropagation))
    td = env.reset()
    with torch.no_grad():
        for _ in range(4):
            td = env.step(actor(td))["next"]
        td = actor(td)
        gen = torch.Generator().manual_seed(0)
        for n_live in (12, 7, 1, 0):
            sfm_in = td.clone()
            for t in reversed(list(env.transform)):  # the inverse chain down to ARP's input
                if t is arp:
                    break
                sfm_in = t.inv(sfm_in)
            ref = arp.inv(sfm_in.clone())["action"]
            live = torch.zeros(12, dtype=torch.bool)
            live[torch.randperm(12, generator=gen)[:n_live]] = True
            got = arp.inv(sfm_in.clone().set(LIVE_KEY, live))["action"]
            torch.testing.assert_close(got[live], ref[live], atol=1e-4, rtol=0)
            assert torch.equal(got[~live], sfm_in["action"][~live]), n_live
            assert torch.equal(arp.last_k[~live], torch.zeros(12 - n_live, dtype=torch.long))


def test_sfm_delta_on_tensors_is_its_inv():
    gen = torch.Generator().manual_seed(0)
    b, k = 16, 5
    td = TensorDict({"action": torch.rand(b, 2, generator=gen) * torch.tensor([0.5, 2.0]) - torch.tensor([0.0, 1.0]),
                     "robot_vel": torch.rand(b, 2, generator=gen) * 0.5,
                     "lidar": 0.3 + torch.rand(b, 64, generator=gen) * 4.7,
                     "agents": TensorDict({"rel_pos": torch.randn(b, k, 2, generator=gen) * 2,
                                           "rel_vel": torch.randn(b, k, 2, generator=gen),
                                           "mask": torch.rand(b, k, generator=gen) > 0.3}, batch_size=[b])},
                    batch_size=[b])
    for params in ({}, {"obstacle_a": 8.0, "obstacle_b": 0.4, "obstacle_d_max": 1.0}):
        sfm = SocialForceDelta(**params)
        ag = td["agents"]
        tensors = sfm.corrected(td["action"], ag["rel_pos"], ag["rel_vel"], ag["mask"], td["robot_vel"], td["lidar"])
        assert torch.equal(tensors, sfm.inv(td.clone())["action"])
        assert not torch.equal(tensors, td["action"])


@pytest.mark.slow
def test_arp_compiled_casts_match_eager():
    """ARP(compile=True) casts with one dynamic-shape kernel: ranges match eager to 1e-4 m for any local-map size."""
    from trl_nav.models import make_actor
    from trl_nav.sim.lidar import cast_rays
    from trl_nav.transforms.robot_pedestrian_propagation import RobotPedestrianPropagation

    arp = RobotPedestrianPropagation(make_actor(), compile=True)
    g = torch.Generator().manual_seed(0)
    for b, k, m in ((8, 63, 20), (5, 17, 3), (8, 40, 11)):
        args = (torch.rand(b, 2, generator=g), torch.rand(b, generator=g), arp.angles, 5.0,
                torch.rand(b, k, 4, generator=g) * 4 - 2,
                torch.cat((torch.rand(b, m, 2, generator=g) * 4 - 2, torch.rand(b, m, 1, generator=g) * 0.3), -1))
        assert torch.allclose(arp._cast(*args), cast_rays(*args), atol=1e-4)


def _arp_observation(b=6, k=5, seed=0):
    """An observation ARP reads: a scan with walls and specks, tracked agents, a goal and the hybrid action."""
    g = torch.Generator().manual_seed(seed)
    lidar = torch.where(torch.rand(b, 64, generator=g) < 0.7, 0.5 + 4.0 * torch.rand(b, 64, generator=g),
                        torch.full((b, 64), 5.0))
    return TensorDict({"lidar": lidar, "goal": torch.stack((1 + 6 * torch.rand(b, generator=g),
                                                             2 * torch.rand(b, generator=g) - 1), -1),
                       "robot_vel": torch.rand(b, 2, generator=g) * torch.tensor([0.5, 0.4]),
                       "action": torch.rand(b, 2, generator=g) * torch.tensor([1.0, 2.0]) - torch.tensor([0.0, 1.0]),
                       "agents": TensorDict({"rel_pos": torch.randn(b, k, 2, generator=g) * 2,
                                             "rel_vel": torch.randn(b, k, 2, generator=g),
                                             "mask": torch.rand(b, k, generator=g) > 0.3}, batch_size=[b])},
                      batch_size=[b])


def test_the_compiled_roll_outs_padding_is_absent():
    """``compile="rollout"`` pads its shapes to MIN_COMPILED_SIZE: the local map's columns and the tracked agents with
    absent entries (eager on those shapes, ARP chooses bit for bit what it chooses without them), one row by rolling
    it out twice (the same roll-out step; the action to float rounding: a batch of 2 rounds its transcendental
    functions otherwise than a batch of 1)."""
    from trl_nav.models import make_actor
    from trl_nav.transforms.robot_pedestrian_propagation import RobotPedestrianPropagation

    torch.manual_seed(0)
    arp = RobotPedestrianPropagation(make_actor())
    padded = RobotPedestrianPropagation(arp.policy, arp.sfm)
    padded._rollout = True  # the compiled roll-out's shapes, without compiling
    for seed, (b, k) in enumerate(((6, 5), (1, 5), (4, 1), (3, 0))):
        td = _arp_observation(b=b, k=k, seed=seed)
        with torch.no_grad():
            (a, k1), (a2, k2) = arp._choose(td), padded._choose(td)
        assert a.shape == (b, 2) and torch.equal(k1, k2)
        assert torch.equal(a, a2) if b > 1 else torch.allclose(a, a2, atol=1e-5)
    with pytest.raises(ValueError, match="compile"):
        RobotPedestrianPropagation(arp.policy, compile="everything")


def test_arp_compiled_rollout_step_matches_eager_and_compiles_once():
    """``compile="rollout"``: one virtual step (cast, policy, SFM delta, clearance, kinematics) as one graph — the
    eager step's values to float tolerance — compiled once for roll-outs of any number of rows, tracked agents and
    local-map columns (dynamic shapes, the sizes 0 and 1 padded away)."""
    from trl_nav.models import make_actor
    from trl_nav.transforms.robot_pedestrian_propagation import RobotPedestrianPropagation, local_map

    torch.manual_seed(0)
    torch._dynamo.reset()
    arp = RobotPedestrianPropagation(make_actor(), compile="rollout")
    g = torch.Generator().manual_seed(1)
    for call in range(3):
        td = _arp_observation(seed=call)
        ag = td["agents"]
        segs, discs = local_map(td["lidar"], arp.angles, 5.0, ag["rel_pos"], ag["mask"], min_columns=2)
        goal = torch.randn(6, 2, generator=g) * 3
        pose = torch.cat((torch.randn(6, 2, generator=g) * 0.3, torch.randn(6, 1, generator=g)), -1)
        args = (ag["rel_pos"], pose, td["robot_vel"], torch.ones(6, dtype=torch.bool), ag["mask"], ag["rel_vel"],
                segs, discs, goal)
        with torch.no_grad(), torch._dynamo.config.patch(error_on_recompile=call > 0), arp._compile_settings():
            compiled, eager = arp._virtual(*args), arp._virtual_step(*args)  # as ARP's roll-out runs them
        for c, e in zip(compiled, eager):
            assert torch.allclose(c.float(), e.float(), atol=1e-4), (c, e)
    with torch.no_grad(), torch._dynamo.config.patch(error_on_recompile=True):
        for seed, (b, k) in enumerate(((1, 5), (3, 1), (7, 0), (40, 30))):
            a, kstar = arp._choose(_arp_observation(b=b, k=k, seed=seed))
            assert a.shape == (b, 2) and bool(torch.isfinite(a).all()) and kstar.shape == (b,)


def test_every_preset_leaves_the_env_generator_where_the_others_do():
    """Common random numbers: stochastic transforms (AT's turns, the noisy tracker) draw from streams of
    their own, so every model of a table sees the same lidar noise, pedestrian targets and resets."""
    from tensordict.nn import TensorDictModule

    from trl_nav.transforms.strategy import PRESETS, TRACKERS, with_strategy

    class Seeker(torch.nn.Module):  # heads for the goal, fast enough to meet walls and people
        def forward(self, lidar, goal):
            return torch.stack((torch.full_like(goal[..., 0], 0.8), goal[..., -1].clamp(-1, 1)), -1)

    policy = TensorDictModule(Seeker(), in_keys=["lidar", "goal"], out_keys=["action"])
    states, turns = {}, {}
    for preset in PRESETS:
        for tracker in TRACKERS:
            env = with_strategy(make_env("empty_ed_35", batch_size=4, seed=5, num_agents=10), preset,
                                policy=policy, tracker=tracker)
            td = env.reset()
            for _ in range(15):
                td = env.step(policy(td))["next"]
            states[preset, tracker] = env.base_env.rng.get_state()
            if preset == "at":
                at = [t for t in env.transform if type(t).__name__ == "AnticipativeTurn"][0]
                turns[tracker] = at.turn_rate.clone()
    first = next(iter(states.values()))
    assert all(torch.equal(first, s) for s in states.values()), [k for k, s in states.items()
                                                                  if not torch.equal(first, s)]
    assert (turns["gt"] != 0).any()  # AT drew its turns (from its own stream), the env did not notice


def _contract_policy():
    from tensordict.nn import TensorDictModule

    class Seeker(torch.nn.Module):
        def forward(self, lidar, goal):
            return torch.stack((torch.full_like(goal[..., 0], 0.8), goal[..., -1].clamp(-1, 1)), -1)

    return TensorDictModule(Seeker(), in_keys=["lidar", "goal"], out_keys=["action"])


def _contract_factories():
    from trl_nav.transforms.anticipative_turn import AnticipativeTurn
    from trl_nav.transforms.robot_pedestrian_propagation import RobotPedestrianPropagation
    from trl_nav.transforms.track_memory import TrackMemory
    from trl_nav.transforms.trackers import LidarTracker, NoisyTracker

    return {"sfm_delta": SocialForceDelta, "app": PedestrianPropagation, "at": AnticipativeTurn,
            "arp": lambda: RobotPedestrianPropagation(_contract_policy()), "noisy": NoisyTracker,
            "lidar_tracker": LidarTracker, "track_memory": TrackMemory}


@pytest.mark.parametrize("name", ["sfm_delta", "app", "at", "arp", "noisy", "lidar_tracker", "track_memory"])
class TestTransformContract:
    """Every strategy / tracker transform under the contract TorchRL holds its own transforms to."""

    def _env(self, name, seed=0, compose=True):
        t = _contract_factories()[name]()
        base = make_env("empty_ed_35", batch_size=3, seed=seed, num_agents=8)
        return TransformedEnv(base, Compose(t) if compose else t), t

    def test_specs_alone_and_in_compose(self, name):
        for compose in (False, True):
            check_env_specs(self._env(name, compose=compose)[0], seed=0)

    def test_partial_reset_leaves_other_rows_untouched(self, name):
        env, _ = self._env(name)
        policy = _contract_policy()
        td = env.reset()
        for _ in range(3):
            td = env.step(policy(td))["next"]
        before = td.clone()
        td["_reset"] = torch.tensor([[True], [False], [False]])
        out = env.reset(td)
        for key in ("lidar", "goal", "robot_vel", ("agents", "rel_pos"), ("agents", "mask")):
            assert torch.equal(out[key][1:], before[key][1:]), key

    def test_same_seed_same_rollout_and_state_dict_round_trip(self, name):
        policy = _contract_policy()
        rolls, made = [], []
        for _ in range(2):
            env, t = self._env(name, seed=4)
            rolls.append(env.rollout(10, policy, break_when_any_done=False))
            made.append(t)
        for key in ("action", ("next", "lidar"), ("next", "agents", "rel_pos")):
            assert torch.equal(rolls[0][key], rolls[1][key]), key
        sd = made[0].state_dict()
        fresh = _contract_factories()[name]()
        fresh.load_state_dict(sd)
        assert all(torch.equal(v, fresh.state_dict()[k]) for k, v in sd.items())


def test_the_obstacle_term_slows_and_turns_a_robot_driving_at_a_wall():
    """SPEC §4.4: the hybrid delta from the scan's returns; zero without returns near, off by default."""
    from trl_nav.io.export import PlannerPipeline
    from trl_nav.models.networks import ActorNet
    from trl_nav.transforms.social_force_delta import obstacle_force

    angles = beam_angles(64, 220.0)
    wall = torch.full((1, 64), 5.0)
    wall[0, 28:36] = 0.6  # a wall 0.6 m straight ahead
    left = torch.full((1, 64), 5.0)
    left[0, 36:44] = 0.6  # the same wall off to the left
    no_agents = {"rel_pos": torch.zeros(1, 4, 2), "rel_vel": torch.zeros(1, 4, 2),
                 "mask": torch.zeros(1, 4, dtype=torch.bool)}
    straight = torch.tensor([[0.8, 0.0]])

    def corrected(scan, **kw):
        t = SocialForceDelta(**kw)
        td = TensorDict({"lidar": scan, "robot_vel": straight.clone(), "action": straight.clone(),
                         "agents": TensorDict(no_agents, batch_size=[1])}, batch_size=[1])
        return t.inv(td)["action"][0]

    assert torch.equal(corrected(wall), straight[0])  # the pedestrian-only model (SPEC §4.1) by default
    ahead = corrected(wall, obstacle_a=3.0)
    assert ahead[0] < 0.8 and abs(float(ahead[1])) < 1e-6  # slows, no turn when the wall is symmetric
    turned = corrected(left, obstacle_a=3.0)
    assert turned[1] < 0  # a wall on the left turns the robot right
    free = torch.full((1, 64), 5.0)
    assert torch.equal(corrected(free, obstacle_a=3.0), straight[0])
    assert torch.equal(obstacle_force(free, angles, a=3.0), torch.zeros(1, 2))
    # The exported pipeline runs the same term (SPEC §4.4: "also in the exported whole pipeline").
    torch.manual_seed(0)
    actor = ActorNet()
    pipe = torch.jit.script(PlannerPipeline(actor, app=False, obstacle={"a": 3.0}))
    plain = torch.jit.script(PlannerPipeline(actor, app=False))
    args = (wall, torch.tensor([[5.0, 0.0]]), no_agents["rel_pos"], no_agents["rel_vel"], no_agents["mask"], straight)
    assert float(pipe(*args)[0, 0]) < float(plain(*args)[0, 0])


def test_strategies_run_on_each_frame_before_the_history_stacks_it():
    """θ_n = 3: the tracker and APP run per step, so every frame the policy sees is the θ_n = 1 pipeline's."""
    from trl_nav.transforms.strategy import with_strategy

    def cmd(td):
        return td.set("action", torch.tensor([[0.6, 0.2]]).expand(4, 2).clone())

    one = with_strategy(make_env("empty_ed_35", batch_size=4, seed=3), "app", tracker="lidar")
    three = with_strategy(make_env("empty_ed_35", batch_size=4, seed=3, history=3), "app", tracker="lidar")
    names = [type(t).__name__ for t in three.transform]
    assert names.index("PedestrianPropagation") < names.index("CatFrames") == len(names) - 1
    r1, r3 = one.rollout(6, cmd, break_when_any_done=False), three.rollout(6, cmd, break_when_any_done=False)
    assert r3["next", "lidar"].shape == (4, 6, 192) and r3["next", "lidar_real"].shape == (4, 6, 64)
    assert (r1["next", "app_circles"][..., 2] > 0).any()  # circles were drawn
    torch.testing.assert_close(r3["next", "lidar"][..., -64:], r1["next", "lidar"], rtol=0, atol=0)
    torch.testing.assert_close(r3["next", "lidar"][:, 1:, 64:128], r1["next", "lidar"][:, :-1], rtol=0, atol=0)
    torch.testing.assert_close(r3["next", "goal"][..., -2:], r1["next", "goal"], rtol=0, atol=0)
    torch.testing.assert_close(r3["action"], r1["action"], rtol=0, atol=0)  # the hybrid action on the newest scan


def test_track_memory_keeps_who_the_tracker_lost_for_coast_s_at_the_prediction():
    from trl_nav.sim.people_tracking import TrackMemory

    mem = TrackMemory(capacity=3, dt=0.2, coast_s=1.0, gate_m=0.5)
    rest = torch.zeros(1, 2)
    pos = torch.tensor([[[2.0, 0.0], [0.0, 0.0], [0.0, 0.0]]])
    vel = torch.tensor([[[0.0, 1.0], [0.0, 0.0], [0.0, 0.0]]])
    seen, lost = torch.tensor([[True, False, False]]), torch.zeros(1, 3, dtype=torch.bool)
    mem.update(pos, vel, seen, rest)
    for step in range(1, 7):  # lost: kept 5 steps (1 s) at 2 m ahead, walking left 1 m/s; gone at the 6th
        p, v, m = mem.update(pos, vel, lost, rest)
        assert int(m.sum()) == (1 if step <= 5 else 0), step
        if step <= 5:
            assert torch.allclose(p[0, 0], torch.tensor([2.0, 0.2 * step])) and torch.allclose(v[0, 0], vel[0, 0])
    # Seen again near the prediction: the report replaces the memory (one person, not two).
    mem.update(pos, vel, seen, rest)
    p, v, m = mem.update(pos + torch.tensor([0.0, 0.2]), vel, seen, rest)
    assert int(m.sum()) == 1 and torch.allclose(p[0, 0], torch.tensor([2.0, 0.2]))
    # The robot turns in place at 1 rad/s: the remembered (standing) person turns the other way in its frame.
    mem = TrackMemory(capacity=3, dt=0.2, coast_s=1.0)
    mem.update(pos, torch.zeros_like(vel), seen, rest)
    p, v, m = mem.update(pos, vel, lost, torch.tensor([[0.0, 1.0]]))
    assert torch.allclose(p[0, 0], torch.tensor([2 * math.cos(-0.2), 2 * math.sin(-0.2)]), atol=1e-6)
    # A reset row forgets; the capacity keeps the nearest.
    p, v, m = mem.update(pos, vel, lost, rest, fresh=torch.tensor([True]))
    assert not m.any()
    mem = TrackMemory(capacity=1, dt=0.2, coast_s=1.0)
    mem.update(torch.tensor([[[1.0, 0.0], [3.0, 0.0]]]), torch.zeros(1, 2, 2), torch.tensor([[True, True]]), rest)
    p, v, m = mem.update(torch.tensor([[[3.0, 0.0], [0.0, 0.0]]]), torch.zeros(1, 2, 2), torch.tensor([[True, False]]),
                         rest)
    assert m.tolist() == [[True]] and p[0, 0].tolist() == [1.0, 0.0]  # the lost one at 1 m before the seen at 3 m
    with pytest.raises(ValueError, match="coast_s >= 0"):
        TrackMemory(coast_s=-1.0)


def test_track_memory_adds_people_out_of_view_where_they_are_and_nothing_with_coast_0():
    """In a crowd, with the ground-truth tracker: coast_s = 0 reports what the env does, bit for bit; with 1 s the
    people it adds are out of the env's report and (constant-velocity predictions of SFM people) near a real one."""
    from trl_nav.sim.geometry import rotate_to_frame
    from trl_nav.transforms.track_memory import TrackMemory

    policy = _contract_policy()
    for coast in (0.0, 1.0):
        env = make_env("empty_ed_35", batch_size=4, seed=2, num_agents=35)
        base = env.base_env
        t = TrackMemory(coast_s=coast)
        env = TransformedEnv(env, t)
        td = env.reset()
        added, near = 0, 0
        for _ in range(40):
            td = env.step(policy(td))
            raw = base._last_tracked
            out = td["next", "agents"]
            if coast == 0.0:
                assert torch.equal(out["mask"], raw[2]) and torch.equal(out["rel_pos"], raw[0]), "coast 0 changed it"
            else:
                true = rotate_to_frame(base.crowd.pos - base.pose[:, None, :2], base.pose[:, 2][:, None])
                gap = torch.linalg.vector_norm(out["rel_pos"][:, :, None] - raw[0][:, None], dim=-1)
                new = out["mask"] & ~(gap.amin(-1) < 1e-6)  # reported, but not by the env
                err = torch.linalg.vector_norm(out["rel_pos"][:, :, None] - true[:, None], dim=-1).amin(-1)
                added += int(new.sum())
                near += int((new & (err < 0.5)).sum())
            td = td["next"]
            if td["done"].any():
                td = env.reset(td.set("_reset", td["done"].clone()))
        if coast == 1.0:
            assert added > 20 and near >= 0.9 * added, (added, near)


def test_track_memory_declares_its_predictions_unbounded():
    """A remembered person walking away is predicted beyond the lidar's range: the env's bounded spec of what the
    sensor sees would reject the report, so the stage declares estimated positions, as the trackers do."""
    from trl_nav.transforms.track_memory import TrackMemory

    env = make_env("empty_ed_35", batch_size=1, seed=0, num_agents=4)
    bounded = env.observation_spec["agents", "rel_pos"]
    mem = TrackMemory(capacity=bounded.shape[-2], coast_s=1.0)
    wrapped = TransformedEnv(env, mem)
    k = bounded.shape[-2]
    pos, vel, mask = torch.zeros(1, k, 2), torch.zeros(1, k, 2), torch.zeros(1, k, dtype=torch.bool)
    pos[0, 0], vel[0, 0], mask[0, 0] = torch.tensor([5.2, 0.0]), torch.tensor([1.0, 0.0]), True
    mem.core.update(pos, vel, mask, torch.zeros(1, 2))
    out = mem.core.update(pos, vel, torch.zeros_like(mask), torch.zeros(1, 2))[0]  # lost: predicted at 5.4 m
    assert float(out[0, 0, 0]) == pytest.approx(5.4)
    assert not bounded.is_in(out) and wrapped.observation_spec["agents", "rel_pos"].is_in(out)


def test_tracker_quality_script_counts_true_and_false_reports():
    """scripts/tracker_quality.py on an empty map with people: every report is true or false, and on an empty map
    with a clean scan nearly all are true (no walls to take for people)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "tracker_quality.py"
    spec = importlib.util.spec_from_file_location("tracker_quality", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    res = mod.measure("empty_ed_35", 0.0, {"num_agents": 12}, {}, None, batch=4, steps=12, seed=0, match_m=0.6)
    assert res["in range"] > 0.5 and res["reports"] > 0.2
    assert res["true"] + res["false"] == pytest.approx(res["reports"])
    assert res["false"] <= 0.2 * res["reports"] and res["false moving"] <= res["false"]


def test_arc_time_to_collision_against_a_finely_stepped_unicycle():
    """The kernel's first contact along the arc equals that of a unicycle stepped every millisecond, to within one
    sample; a straight line and a turn in place are the closed-form cases."""
    from trl_nav.sim.collision import arc_time_to_collision
    from trl_nav.sim.kinematics import step_unicycle

    g = torch.Generator().manual_seed(0)
    b, n, radius, horizon, step = 256, 16, 0.35, 2.0, 0.1
    pts = (torch.rand(b, n, 2, generator=g) * torch.tensor([4.0, 6.0]) - torch.tensor([0.5, 3.0]))
    valid = torch.rand(b, n, generator=g) < 0.8
    v = torch.rand(b, generator=g) * 1.2
    w = (torch.rand(b, generator=g) * 2 - 1) * 2.0
    got = arc_time_to_collision(pts, valid, v, w, radius, horizon, step)
    pose = torch.zeros(b, 3)
    ref = torch.full((b,), float("inf"))
    fine = 0.001
    for i in range(int(horizon / fine) + 1):
        d = torch.linalg.vector_norm(pts - pose[:, None, :2], dim=-1)
        touch = ((d < radius) & valid).any(-1) & torch.isinf(ref)
        ref = torch.where(touch, torch.full_like(ref, i * fine), ref)
        pose = step_unicycle(pose, torch.stack((v, w), -1), fine)
    hit = torch.isfinite(ref) & (ref <= horizon - step)
    assert hit.sum() > 50 and (~torch.isfinite(ref)).sum() > 20  # both kinds of rows occur
    assert torch.isinf(got[~torch.isfinite(ref)]).all()
    assert ((got[hit] - ref[hit]) >= -1e-4).all() and ((got[hit] - ref[hit]) <= step + 1e-4).all()
    one = torch.tensor([[[1.0, 0.0]]])
    yes = torch.tensor([[True]])
    assert float(arc_time_to_collision(one, yes, torch.tensor([1.0]), torch.tensor([0.0]), 0.35, 1.0)) \
        == pytest.approx(0.7)
    assert torch.isinf(arc_time_to_collision(one, yes, torch.tensor([0.0]), torch.tensor([1.0]), 0.35, 1.0)).all()


def test_collision_monitor_slows_the_command_to_keep_the_time_to_contact():
    """A wall 1 m ahead, the robot commanding 1 m/s straight at it: contact after 0.65 m (0.3 m radius + 0.05 m
    margin), the last clear sample at 0.6 s, so with 1 s kept v becomes 0.6 (and ω with it, or by no less than
    min_turn_scale).
    Reversing, a free scan and a command that turns away from the wall pass unchanged."""
    from trl_nav.transforms import CollisionMonitor

    wall = torch.full((1, 64), 5.0)
    wall[0, 26:38] = 1.0

    def out(action, scan=wall, **kw):
        td = TensorDict({"lidar": scan.clone(), "action": torch.tensor([action])}, batch_size=[1])
        return CollisionMonitor(**kw).inv(td)["action"][0].tolist()

    assert out([1.0, 0.2]) == pytest.approx([0.6, 0.12])
    assert out([1.0, 0.2], min_turn_scale=1.0) == pytest.approx([0.6, 0.2])
    assert out([1.0, 0.2], min_turn_scale=0.8) == pytest.approx([0.6, 0.16])
    near = torch.full((1, 64), 5.0)
    near[0, 26:38] = 0.36  # within the margin already: the robot stops, and turns only by min_turn_scale
    assert out([1.0, 0.5], scan=near) == pytest.approx([0.0, 0.0])
    assert out([1.0, 0.5], scan=near, min_turn_scale=0.3) == pytest.approx([0.0, 0.15])
    assert out([-0.2, 0.5]) == pytest.approx([-0.2, 0.5])
    assert out([1.0, 0.0], scan=torch.full((1, 64), 5.0)) == pytest.approx([1.0, 0.0])
    assert out([0.3, 1.0]) == pytest.approx([0.3, 1.0])  # a tight turn away reaches nothing within 1 s
    assert out([1.0, 0.0], time_before_collision_s=0.5) == pytest.approx([1.0, 0.0])  # 0.6 s > 0.5 s kept
    g = torch.Generator().manual_seed(0)
    noisy = (torch.full((1, 64), 2.0) + 0.8 * torch.randn(1, 64, generator=g)).clamp(0.0, 5.0)
    noisy[0, 26:38] = 1.0  # the wall ahead, in a scan whose noise estimate is far above 0.3 m
    assert out([1.0, 0.2], scan=noisy, max_noise_m=0.3) == pytest.approx([1.0, 0.2])  # the gate stands it down
    assert out([1.0, 0.2], scan=noisy)[0] < 0.7
    assert out([1.0, 0.2], max_noise_m=0.3) == pytest.approx([0.6, 0.12])  # a clean scan: the gate changes nothing
    for bad in ({"min_turn_scale": 1.5}, {"time_before_collision_s": 0.0}, {"margin_m": -0.1}, {"max_noise_m": -1}):
        with pytest.raises(ValueError):
            CollisionMonitor(**bad)


def test_collision_monitor_stops_a_robot_driving_at_a_wall_before_contact():
    """In the env: a constant 1 m/s command straight at the map's boundary wall collides without the monitor and
    never with it; with it the robot comes to a stop within a few centimetres of the margin."""
    from trl_nav.transforms.strategy import with_strategy

    results = {}
    for names in ([], ["collision_monitor"]):
        env = with_strategy(make_env("empty", batch_size=1, seed=0, lidar_noise_std=0.0), names)
        base = env.base_env
        td = env.reset()
        east = base.world.size_m[0]
        base.pose[:] = torch.tensor([[east - 3.0, 5.0, 0.0]])  # 3 m from the east wall, facing it
        base.goal_pos[:] = torch.tensor([[2.0, 5.0]])  # behind the robot: never reached here
        td = env.step(td.set("action", torch.zeros(1, 2)))["next"]  # a scan from the new pose
        collided = False
        for _ in range(40):
            td = env.step(td.set("action", torch.tensor([[1.0, 0.0]])))["next"]
            collided |= bool(td["events", "collision_wall"].any())
            if bool(td["done"].any()):
                break
        results[bool(names)] = (collided, float(td["lidar"][0, 31:33].min()))
    assert results[False][0]
    assert not results[True][0] and 0.35 <= results[True][1] < 0.5
