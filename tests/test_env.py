"""NavEnv: specs, partial resets, determinism, scenarios, the tunnelling case in the env."""

from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

import trl_nav
from trl_nav import make_env
from trl_nav.envs.config import NavEnvConfig
from trl_nav.envs.nav_env import NavEnv
from trl_nav.typed_config import ConfigError


@pytest.mark.parametrize("scenario, kw", [("train", {}), ("empty_ed_35", {"num_agents": 5}),
                                          ("train", {"history": 3}), ("building2_pd_20", {"num_agents": 4})])
def test_check_env_specs(scenario, kw):
    check_env_specs(make_env(scenario, batch_size=3, **kw))


def test_bare_env_specs_and_keys():
    env = NavEnv(NavEnvConfig(map="empty", num_agents=3, agent_model="sfm"), batch_size=2)
    check_env_specs(env)
    td = env.reset()
    assert td["lidar"].shape == (2, 64) and td["goal"].shape == (2, 2)
    assert td["agents", "rel_pos"].shape == (2, 10, 2) and td["agents", "mask"].dtype == torch.bool
    assert td["truth", "agent_pos"].shape == (2, 3, 2)


def _rollout(seed, steps=60, **kw):
    env = make_env("empty_ed_35", batch_size=4, seed=seed, num_agents=6, **kw)
    torch.manual_seed(123)  # the random policy uses the global RNG; the env uses its own
    return env.rollout(steps, break_when_any_done=False)


def test_same_seed_same_rollout_different_seed_differs():
    a, b, c = _rollout(1), _rollout(1), _rollout(2)
    for key in ("lidar", "goal", ("truth", "agent_pos"), ("next", "reward")):
        assert torch.equal(a[key], b[key]), key
    assert not torch.equal(a["lidar"], c["lidar"])


def test_partial_reset_touches_only_masked_rows():
    env = make_env("train", batch_size=4, seed=0, lidar_noise_std=0.0)
    td = env.reset()
    base = env.base_env
    pose_before = base.pose.clone()
    goal_before = base.goal_pos.clone()
    td["_reset"] = torch.tensor([[True], [False], [True], [False]])
    out = env.reset(td)
    assert torch.equal(base.pose[[1, 3]], pose_before[[1, 3]])
    assert not torch.equal(base.pose[[0, 2]], pose_before[[0, 2]])
    assert not torch.equal(base.goal_pos[0], goal_before[0])
    assert torch.equal(out["lidar"][[1, 3]], td["lidar"][[1, 3]])


def test_partial_reset_tracks_only_the_reset_rows_and_returns_what_a_full_recompute_does():
    """A partial reset tracks people anew only in its rows; the others keep what the step before tracked:
    the whole reset output equals that of recomputing every row, bit for bit."""
    envs = [NavEnv(NavEnvConfig(map="building2", num_agents=20, agent_model="sfm"), batch_size=8, seed=5)
            for _ in range(2)]
    for env in envs:
        env.reset()
    gen = torch.Generator().manual_seed(0)
    tracked = 0
    for i in range(12):
        action = torch.rand(8, 2, generator=gen) * torch.tensor([0.5, 2.0]) - torch.tensor([0.0, 1.0])
        mask = torch.rand(8, 1, generator=gen) < 0.3
        outs = []
        for j, env in enumerate(envs):
            env.step(TensorDict({"action": action}, batch_size=[8]))
            if j:
                env._last_tracked = None  # force the full recompute
            outs.append(env._reset(TensorDict({"_reset": mask}, batch_size=[8])))
        assert (outs[0] == outs[1]).all(), f"reset {i}"
        tracked += int(outs[0]["agents", "mask"].sum())
    assert tracked > 0  # people were tracked: the comparison covers them


def test_history_transform_refills_on_partial_reset():
    env = make_env("train", batch_size=2, seed=0, history=3, lidar_noise_std=0.0)
    td = env.reset()
    assert td["lidar"].shape == (2, 192)
    # After reset, every frame of the history is the reset observation.
    assert torch.equal(td["lidar"][:, :64], td["lidar"][:, 128:])
    td = env.rand_step(td)
    td = env.step_mdp(td) if hasattr(env, "step_mdp") else td["next"]
    td["_reset"] = torch.tensor([[True], [False]])
    out = env.reset(td)
    assert torch.equal(out["lidar"][0, :64], out["lidar"][0, 128:])
    assert torch.equal(out["lidar"][1], td["lidar"][1])


def test_fast_agent_collides_in_env():
    env = NavEnv(NavEnvConfig(map="empty", num_agents=1, agent_model="cvm"), batch_size=1, seed=0)
    env.reset()
    env.pose[:] = torch.tensor([[10.0, 10.0, 3.14159265]])  # facing -x
    env.crowd.pos[:] = torch.tensor([[[9.39, 10.0]]])
    env.crowd.vel[:] = torch.tensor([[[5.1, 0.0]]])  # 1.02 m per step, passes through the robot
    td = env._step(TensorDict({"action": torch.tensor([[1.0, 0.0]])}, batch_size=[1]))
    assert bool(td["events", "collision_agent"][0]) and bool(td["terminated"][0, 0])


def test_goal_and_collision_terminate_and_reward_sums():
    env = make_env("train", batch_size=8, seed=0)
    td = env.rollout(120, break_when_any_done=False)
    terms = td["next", "reward_terms"]
    total = sum(terms[k] for k in terms.keys())
    assert torch.allclose(total[..., None], td["next", "reward"], atol=1e-5)
    col = td["next", "events", "collision_wall"]
    assert torch.equal(col & ~td["next", "terminated"][..., 0], torch.zeros_like(col))


def test_unknown_scenario_and_override_list_valid_names():
    with pytest.raises(ValueError, match="valid scenarios:.*building2_pd_20"):
        make_env("nowhere")
    with pytest.raises(ValueError, match="valid overrides:.*num_agents"):
        make_env("train", num_agent=3)
    with pytest.raises(ValueError, match="agent_model"):
        make_env("train", agent_model="boids")


def test_forced_crossings_hit_a_robot_driving_straight_at_nominal_speed():
    """E5 geometry: without jitter, every one of the 12 cases hits a robot driving straight at 0.8 m/s,
    at the first agent's crossing time s_c / 0.8 (minus the contact distance), whatever the agent speed."""
    from trl_nav.sim.crossings import CROSSING_CASES, E5_CASES

    n = E5_CASES
    first = [min(case, key=lambda a: a[1]) for case in CROSSING_CASES[:E5_CASES]]  # (θ, s_c) of the first crossing
    first_sc = torch.tensor([s for _, s in first])
    th = torch.deg2rad(torch.tensor([t for t, _ in first]))
    for v in (1.0, 6.0):
        env = make_env("empty_crossing", batch_size=n, seed=1, crossing_speed=v, crossing_jitter=(0.0, 0.0),
                       lidar_noise_std=0.0)
        td = env.reset()
        hit_step = torch.full((n,), -1)
        for k in range(45):
            td["action"] = torch.tensor([[0.8, 0.0]]).expand(n, 2)
            td = env.step(td)["next"]
            hit = td["events", "collision_agent"]
            hit_step = torch.where(hit & (hit_step < 0), k + 1, hit_step)
        assert (hit_step > 0).all(), f"v={v}: cases {torch.nonzero(hit_step < 0).flatten().tolist()} missed"
        dt = env.base_env.cfg.dt
        t_cross = first_sc / 0.8 / dt  # steps until the robot's centre reaches c
        # Contact (0.6 m) comes at most 0.6 / |v_a·û_a − 0.8·û_r| before the crossing.
        v_rel = torch.linalg.vector_norm(torch.stack((-v * torch.cos(th) - 0.8, -v * torch.sin(th)), -1), dim=-1)
        assert ((hit_step <= t_cross + 1) & (hit_step >= t_cross - 0.6 / (v_rel * dt) - 1)).all(), hit_step


def test_crossing_jitter_is_seeded_and_rows_cycle_through_cases():
    a = make_env("empty_crossing", batch_size=24, seed=3, crossing_speed=2.0)
    b = make_env("empty_crossing", batch_size=24, seed=3, crossing_speed=2.0)
    a.reset(), b.reset()
    ca, cb = a.base_env.crowd, b.base_env.crowd
    assert torch.equal(ca.pos, cb.pos) and torch.equal(ca.case[:12], ca.case[12:])
    assert not torch.equal(ca.pos[:12], ca.pos[12:])  # the repetitions differ by their jitter
    assert ca.active.sum(-1).tolist()[:12] == [1] * 5 + [2] * 4 + [3] * 3
    with pytest.raises(ValueError, match="crossing_speed"):
        make_env("empty_crossing", crossing_speed=0.0)
    with pytest.raises(ValueError, match="fixed_start"):
        make_env("empty_ed_35", agent_model="crossing", num_agents=3)


def test_lidar_subrays_see_a_post_between_two_beams(tmp_path):
    # A 10 cm post 2 m straight ahead, half-way between two beams (3.5 deg apart: 12 cm at 2 m): one ray per beam
    # misses it, the min over each beam's sector (what the deployed controller does with a dense scan) does not.
    import json

    data = json.loads((Path(trl_nav.__file__).parent / "maps" / "data" / "empty.geojson").read_text())
    # 64 beams symmetric about the heading: the two central ones at +-1.75 deg, none straight ahead
    c = (10.0, 10.0)
    x, y = c[0] + 2.0, c[1]
    post = [[x + dx, y + dy] for dx, dy in ((-0.05, -0.05), (0.05, -0.05), (0.05, 0.05), (-0.05, 0.05), (-0.05, -0.05))]
    data["features"].append({"type": "Feature", "properties": {"kind": "wall"},
                             "geometry": {"type": "Polygon", "coordinates": [post]}})
    path = tmp_path / "post.geojson"
    path.write_text(json.dumps(data))
    scans = {}
    for s in (1, 3, 8):
        env = NavEnv(NavEnvConfig(map=str(path), fixed_start=(c[0], c[1], 0.0), fixed_goal=(15.0, 10.0),
                                  lidar_subrays=s), batch_size=1, seed=0)
        scans[s] = env.reset()["lidar"][0]
    assert float(scans[1].min()) > 4.9  # the post is invisible to single rays
    for s in (3, 8):
        assert 1.9 < float(scans[s].min()) < 2.0  # seen by the beams around it, at its distance
    assert bool((scans[3] <= scans[1] + 1e-6).all())  # an odd count includes the centre ray: never farther
    with pytest.raises(ConfigError, match="lidar_subrays"):
        NavEnvConfig(lidar_subrays=0)


@pytest.mark.parametrize("redraw", ["dense", "opaque"])
def test_compiled_step_is_the_eager_step_in_one_graph(redraw, monkeypatch):
    """``compile_step``: the whole world step as one graph — the same roll-out as eager (float rounding), through
    partial resets and both noises (the same draws, in the same order: the env generator ends in the same state),
    compiled once (no recompilation, no fallback to eager). Pedestrian targets redrawn in the graph for every agent
    (small crowds) or by the opaque operator for the arrived agents only (large ones)."""
    from trl_nav.envs.crowds import SocialForceCrowd
    from trl_nav.sim.pedestrians import WaypointField

    subset, arrivals = WaypointField._redraw_subset, []

    def counted(self, pos, target, arrived, *args):
        if torch.compiler.is_compiling():  # the compiled step must not trace it
            raise AssertionError("the opaque redraw was traced")
        arrivals.append(int(arrived.sum()))
        return subset(self, pos, target, arrived, *args)

    monkeypatch.setattr(WaypointField, "_redraw_subset", counted)
    if redraw == "opaque":
        monkeypatch.setattr(SocialForceCrowd, "REDRAW_SUBSET_MIN_AGENTS", 0)
    counters = torch._dynamo.utils.counters

    def run(compile_step):
        torch._dynamo.reset()
        counters.clear()
        cfg = NavEnvConfig(map="train", num_agents=8, agent_model="sfm", actuator_noise_std=0.05,
                           goal_noise_std=(0.05, 0.02), compile_step=compile_step)
        env = NavEnv(cfg, batch_size=3, seed=4)
        td, gen, out = env.reset(), torch.Generator().manual_seed(0), []
        low, high = env.action_spec.space.low, env.action_spec.space.high
        for i in range(80):
            td.set("action", low + (high - low) * torch.rand(3, 2, generator=gen))
            with torch._dynamo.config.patch(error_on_recompile=i > 0):
                step, td = env.step_and_maybe_reset(td)
            out.append(step["next"].select("lidar", "goal", "reward", "done", ("truth", "robot_pose"),
                                           ("truth", "agent_pos"), ("agents", "rel_pos")).clone())
        return torch.stack(out), env.rng.get_state()

    eager, eager_rng = run(False)
    assert len(arrivals) == 80 and sum(arrivals) > 0  # the eager step redraws the arrived (some did)
    arrivals.clear()
    fused, fused_rng = run(True)
    assert sum(arrivals) > 0 if redraw == "opaque" else not arrivals  # compiled: by the operator, or in the graph
    assert counters["stats"]["unique_graphs"] == 1 and not counters["graph_break"]  # one graph, unbroken
    assert int(eager["done"].sum()) >= 3  # episodes ended and rows were reset in between
    assert torch.equal(eager["done"], fused["done"]) and torch.equal(eager_rng, fused_rng)
    for key, value in eager.items(include_nested=True, leaves_only=True):
        assert torch.allclose(fused[key].float(), value.float(), atol=1e-4), key
