"""Correctness under stress: honest collisions, observations that describe their state, specs that hold,
and bad input as named errors before anything is written (issue 17). Each test failed before its fix."""

import logging

import pytest
import torch
import yaml
from torchrl.envs.utils import check_env_specs

from trl_nav import make_env
from trl_nav.envs.config import NavEnvConfig
from trl_nav.envs.nav_env import NavEnv
from trl_nav.sim.lidar import cast_rays
from trl_nav.sim.replay import load_tracks
from trl_nav.typed_config import ConfigError


def _ray_cast_truth(env, td):
    """The scan a noise-free lidar reads at ``td``'s reported pose, against every wall and active agent."""
    base = env.base_env
    pose = td["truth", "robot_pose"]
    n = pose.shape[0]
    segs = torch.as_tensor(base.world.segments, dtype=torch.float32).expand(n, -1, -1)
    circles = None
    if base.crowd.num_agents:
        ap = td["truth", "agent_pos"]
        circles = torch.cat((ap, torch.full_like(ap[..., :1], base.cfg.agent_radius)), -1)
    return cast_rays(pose[:, :2], pose[:, 2], base.beam_angles, base.cfg.range_max, segs, circles)


@pytest.mark.parametrize("scenario, agents", [("train", 0), ("empty_ed_35", 12)])
def test_terminal_observations_describe_the_state_they_report(scenario, agents):
    env = make_env(scenario, batch_size=16, seed=1, lidar_noise_std=0.0, num_agents=agents)
    td = env.rollout(120, break_when_any_done=False)  # TorchRL's auto partial resets
    nxt = td["next"].reshape(-1)
    done = nxt["done"].squeeze(-1)
    assert done.sum() >= 5  # random driving ends episodes
    err = (nxt["lidar"] - _ray_cast_truth(env, nxt)).abs().amax(-1)
    assert float(err[done].max()) < 1e-4, "a terminal scan comes from another state than its pose"
    assert float(err.max()) < 1e-4


def test_cvm_respawns_are_not_swept_through_the_robot_and_keep_clear_of_it():
    from trl_nav.envs.audit import audit_agent_collisions

    # Before the fix: 454 of 823 flags were phantoms and 40 respawns landed on the robot (B = 256, 300 steps).
    r = audit_agent_collisions("empty_cvm_3", batch=128, steps=150, seed=3)
    assert r["respawns"] > 100 and r["collision_flags"] > 0
    assert r["phantom"] == 0, f"{r['phantom']} of {r['collision_flags']} agent collisions had no physical contact"
    assert r["respawns_near_robot"] == 0 and r["jumps_unflagged"] == 0


def _write_tracks(path, tracks):
    """``tracks`` = {id: [(frame, x, y), ...]} → a 4-column ETH-style file (frames step 10 at 2.5 Hz)."""
    rows = [f"{f} {i} {x} {y}" for i, pts in tracks.items() for f, x, y in pts]
    path.write_text("\n".join(sorted(rows, key=lambda r: int(r.split()[0]))) + "\n")
    return path


def test_replay_slots_are_reused_by_concurrency_and_overflow_is_reported(tmp_path, caplog):
    # Tracks 1 and 3 overlap in time; track 2 starts after track 1 ends: two slots hold all three.
    f = _write_tracks(tmp_path / "t.txt", {
        1: [(0, 1.0, 1.0), (100, 5.0, 1.0)],
        3: [(0, 1.0, 8.0), (300, 9.0, 8.0)],
        2: [(150, 2.0, 4.0), (300, 6.0, 4.0)],
    })
    tr = load_tracks(f, fps=2.5, dt=0.2, max_agents=2)
    assert tr.dropped_tracks == 0 and tr.replayed_fraction == 1.0 and tr.num_tracks == 3
    steps = tr.active.sum(0)
    assert tr.active.any(-1)[-1]  # the last recorded step is replayed
    # Every pedestrian-step of the recording is replayed: track 2 took track 1's slot. One sample is 50
    # frames (the smallest frame step) = 0.4 s: tracks of 0.8, 2.4 and 1.2 s span 5, 13 and 7 env steps.
    assert int(steps.sum()) == 5 + 13 + 7
    with caplog.at_level(logging.WARNING, logger="trl_nav.sim.replay"):
        one = load_tracks(f, fps=2.5, dt=0.2, max_agents=1)
    assert one.dropped_tracks == 1 and 0 < one.replayed_fraction < 1
    assert "1 of 3 tracks do not fit in 1 agent slots" in caplog.text


def _replay_env(tmp_path, tracks, start=(5.0, 5.0, 0.0), goal=(15.0, 5.0), batch=8, seed=0):
    f = _write_tracks(tmp_path / "crowd.txt", tracks)
    cfg = NavEnvConfig(map="empty", num_agents=2, agent_model="replay", replay_file=str(f), fixed_start=start,
                       fixed_goal=goal)
    return NavEnv(cfg, batch_size=batch, seed=seed)


def test_replayed_pedestrians_appearing_are_not_swept_from_their_slot(tmp_path):
    # One pedestrian walks far from the robot; later another appears at (10, 10): the line from the slot's
    # old value (0, 0) to there passes through the robot at (5, 5).
    env = _replay_env(tmp_path, {1: [(0, 15.0, 15.0), (20, 15.5, 15.0)],
                                 2: [(200, 10.0, 10.0), (400, 11.0, 10.0)]}, batch=16)
    appeared = hits = 0
    td = env.reset()
    for _ in range(60):  # a standing robot, far from both pedestrians' walks
        td["action"] = torch.zeros(16, 2)
        td = env.step(td)["next"].clone()
        hits += int(td["events", "collision_agent"].sum())
        appeared += int(env.crowd.teleported.sum())
    assert appeared > 0 and hits == 0


def test_replay_episodes_start_clear_of_the_pedestrians_present(tmp_path):
    # A pedestrian stands on the robot's start for the first half of the recording.
    env = _replay_env(tmp_path, {1: [(0, 5.0, 5.0), (250, 5.2, 5.0)], 2: [(250, 1.0, 1.0), (500, 1.0, 2.0)]},
                      batch=64)
    td = env.reset()
    d = torch.linalg.vector_norm(env.crowd.pos - env.pose[:, None, :2], dim=-1)
    assert ((d >= env.cfg.agent_start_clearance) | ~env.crowd.active).all()
    td["action"] = torch.zeros(64, 2)
    assert not env.step(td)["next", "events", "collision_agent"].any()
    assert td["lidar"].amin() > 0.3


def test_tracker_specs_hold_over_many_seeds():
    from trl_nav.transforms.strategy import with_strategy

    for seed in range(20):  # 6 of 30 seeds broke the 5.3 m bound of agents/rel_pos before
        check_env_specs(with_strategy(make_env("empty_ed_35", batch_size=8, seed=seed), "at", tracker="noisy"),
                        seed=seed)
    for seed in range(3):
        check_env_specs(with_strategy(make_env("empty_ed_35", batch_size=4, seed=seed), "hybrid", tracker="lidar"),
                        seed=seed)


# ----------------------------------------------------------------------------- env arguments
@pytest.mark.parametrize("kwargs, key", [
    ({"batch_size": 0}, "batch_size"), ({"batch_size": -3}, "batch_size"), ({"num_beams": 0}, "num_beams"),
    ({"dt": 0.0}, "dt"), ({"dt": -0.2}, "dt"), ({"dt": float("nan")}, "dt"), ({"robot_radius": 0.0}, "robot_radius"),
    ({"history": 0}, "history"), ({"num_agents": "abc"}, "num_agents"), ({"lidar_noise_std": -1.0}, "lidar_noise_std"),
    ({"range_max": float("inf")}, "range_max"), ({"v_min": 2.0}, "v_min"),
])
def test_make_env_rejects_bad_values_by_name(kwargs, key):
    with pytest.raises(ValueError, match=key):
        make_env("empty", **kwargs)


def test_map_files_reject_non_finite_resolution_and_origin(tmp_path):
    from PIL import Image

    from trl_nav.maps import load_map
    from trl_nav.maps.polygon import MapFormatError

    Image.new("L", (20, 20), 254).save(tmp_path / "m.pgm")
    for res, origin, key in ((".nan", "[0, 0, 0]", "resolution"), (".inf", "[0, 0, 0]", "resolution"),
                             ("0.05", "[.nan, 0, 0]", "origin"), ("0.05", "[0, -.inf, 0]", "origin")):
        (tmp_path / "m.yaml").write_text(f"image: m.pgm\nresolution: {res}\norigin: {origin}\nnegate: 0\n"
                                         "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
        with pytest.raises(MapFormatError, match=key):
            load_map(str(tmp_path / "m.yaml"))
    (tmp_path / "g.geojson").write_text('{"type": "FeatureCollection", "bbox": [0, 0, NaN, 10], "features": []}')
    with pytest.raises(MapFormatError, match="bbox"):
        load_map(str(tmp_path / "g.geojson"))


def test_pd_sampling_failure_names_the_pd_request():
    from trl_nav.sim.sampling import SamplingError

    with pytest.raises(SamplingError, match=r"PD start/goal pair with an RRT path of 40.0-45.0 m"):
        make_env("empty", goal_mode="pd", goal_dist_range=(40.0, 45.0)).reset()


# ----------------------------------------------------------------------------- recipes and CLI
def _cli(*argv):
    from trl_nav.cli import main

    with pytest.raises(SystemExit) as exc:
        main(list(argv))
    return exc.value.code


TINY_RECIPE = {
    "env": {"scenario": "empty", "batch_size": 4},
    "collector": {"total_frames": 1536, "frames_per_batch": 256, "init_random_frames": 512},
    "buffer": {"size": 10000, "batch_size": 32},
    "optim": {"updates_per_batch": 3},
    "eval": {"every_frames": 100000, "episodes": 2},
    "logger": {"checkpoint_every_frames": 256, "log_every_frames": 256, "tensorboard": False},
}


def _recipe(tmp_path, **over):
    data = {k: dict(v) for k, v in TINY_RECIPE.items()}
    for k, v in over.items():
        data[k].update(v)
    data["logger"].setdefault("dir", str(tmp_path / "run"))
    path = tmp_path / "r.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("override", [
    "collector.total_frames=0", "collector.total_frames=-5", "collector.frames_per_batch=0", "buffer.batch_size=0",
    "env.batch_size=0", "eval.every_frames=0", "logger.log_every_frames=0", "logger.checkpoint_every_frames=0",
    "optim.gamma=1.5", "env.history=0", "env.overrides.num_agents=abc", "env.scenario=nowhere",
    "env.overrides.dt=0", "eval.scenario=nowhere",
])
def test_bad_recipe_values_are_named_errors_before_anything_is_written(tmp_path, override, capsys):
    recipe = _recipe(tmp_path)
    assert _cli("train", str(recipe), override) == 2
    err = capsys.readouterr().err
    assert override.split("=")[0].split(".")[-1] in err or override.split("=")[1] in err, err
    assert not (tmp_path / "run").exists()


def test_resume_without_a_checkpoint_is_refused_unless_asked_to_start_fresh(tmp_path, capsys):
    recipe = _recipe(tmp_path, collector={"total_frames": 256, "init_random_frames": 0})
    assert _cli("train", str(recipe), "--resume") == 2
    assert "no checkpoint" in capsys.readouterr().err and not (tmp_path / "run").exists()
    # Overrides after the flags are taken too.
    from trl_nav.cli import main

    main(["train", str(recipe), "--resume", "--fresh-if-missing", "optim.updates_per_batch=1"])
    out = capsys.readouterr().out.strip().splitlines()[-1]
    assert '"frames": 256' in out and '"updates": 1' in out


def test_eval_recipe_overrides_are_applied_or_refused(tmp_path, capsys):
    from trl_nav.eval.harness import load_recipe

    path = tmp_path / "e.yaml"
    path.write_text(yaml.safe_dump({"name": "e", "episodes": 50, "scenarios": {"s": {"scenario": "empty"}},
                                    "models": {"m": {"strategy": "op_ddpg"}}}))
    r = load_recipe(path, ["episodes=3", "scenarios.s.overrides.num_agents=2"])
    assert r.episodes == 3 and r.scenarios["s"].overrides == {"num_agents": 2}
    with pytest.raises(ConfigError, match="lidar_noise_std"):
        load_recipe(path, ["lidar_noise_std=0.2"])
    with pytest.raises(ConfigError, match="episodes"):
        load_recipe(path, ["episodes=0"])
    with pytest.raises(ConfigError, match="num_agents"):
        load_recipe(path, ["scenarios.s.overrides.num_agents=abc"])
    assert _cli("eval", str(path), "bogus.key=1", "--out", str(tmp_path / "o")) == 2
    assert not (tmp_path / "o").exists()
    assert _cli("eval", "--scenario", "empty", "--episodes", "0") != 0
    assert _cli("eval", "--scenario", "empty", "--episodes", "2", "num_agents=abc") == 2
    assert "num_agents" in capsys.readouterr().err


def test_resumed_runs_keep_progress_monotone_clean_temp_files_and_make_every_update(tmp_path, capsys):
    from trl_nav.train.checkpoint import load_checkpoint
    from trl_nav.train.config import TrainConfig
    from trl_nav.train.ddpg import resume_or_start
    from trl_nav.typed_config import load_config

    (tmp_path / "a").mkdir()
    t = resume_or_start(load_config(TrainConfig, _recipe(tmp_path / "a")), False)
    t.train()
    assert t.updates == t.scheduled_updates(1536) == 5 * 3  # batches 2..6 learn

    (tmp_path / "b").mkdir()
    recipe = _recipe(tmp_path / "b")
    cut = load_config(TrainConfig, recipe, ["collector.total_frames=768"])
    first = resume_or_start(cut, False)
    first.train()
    run = tmp_path / "b" / "run"
    # A killed run: rows past its checkpoint in progress.csv, a temp file of an interrupted write.
    with open(run / "progress.csv", "a") as f:
        f.write("1024,99,1.0,0,0,0,0,,,,,1.0\n")
    (run / "tmpdeadbeef.tmp").write_bytes(b"half a checkpoint")
    resumed = resume_or_start(load_config(TrainConfig, recipe), True)
    assert not (run / "tmpdeadbeef.tmp").exists()
    resumed.train()
    frames = [int(line.split(",")[0]) for line in (run / "progress.csv").read_text().splitlines()[1:]]
    assert frames == sorted(frames) and len(frames) == len(set(frames))
    ckpt = load_checkpoint(run / "checkpoint.pt")
    assert ckpt["frames"] == 1536 and ckpt["updates"] == t.updates  # the refill's updates are made up


def test_demo_without_a_policy_is_an_error_naming_where_to_get_one(tmp_path, capsys):
    assert _cli("demo", "--checkpoint", str(tmp_path / "none.pt"), "--episodes", "1") == 2
    err = capsys.readouterr().err
    assert "checkpoint not found" in err and "checkpoints/op_ddpg.pt" in err and "TRL_NAV_CHECKPOINT" in err


def test_the_world_flushes_float32_subnormals_to_zero():
    torch.set_flush_denormal(False)
    try:
        tiny = torch.tensor([1e-39], dtype=torch.float32)
        assert float(tiny * 1.0) != 0.0  # a subnormal survives without flush-to-zero
        NavEnv(NavEnvConfig(map="empty"), batch_size=1)
        assert float(tiny * 1.0) == 0.0
    finally:
        torch.set_flush_denormal(True)
