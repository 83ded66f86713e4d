"""Gymnasium entry points, observation transforms and the CLI's map / demo commands."""

import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import trl_nav  # noqa: F401  (registers trl_nav/Nav-v0)
from trl_nav import make_env
from trl_nav.envs.observation import LidarNoise

ROOT = Path(__file__).resolve().parents[1]


def test_gymnasium_single_and_vector():
    env = gym.make("trl_nav/Nav-v0", scenario="empty")
    obs, _ = env.reset(seed=3)
    assert obs["lidar"].shape == (64,) and env.observation_space.contains(obs)
    obs2, _ = gym.make("trl_nav/Nav-v0", scenario="empty").reset(seed=3)
    assert np.array_equal(obs["lidar"], obs2["lidar"])
    obs, r, term, trunc, info = env.step(np.array([0.5, 0.0], np.float32))
    assert isinstance(r, float)
    assert set(info["reward_terms"]) == {"step", "distg", "col", "turn", "clear", "goal", "smooth"}
    venv = gym.make_vec("trl_nav/Nav-v0", num_envs=3, vectorization_mode="vector_entry_point", scenario="empty")
    obs, _ = venv.reset(seed=0)
    assert obs["lidar"].shape == (3, 64)
    venv.action_space.seed(0)
    assert venv.action_space.contains(venv.action_space.sample())
    # Straight ahead at full speed ends every episode (goal or wall: the 20 m map's diagonal is
    # 141 steps of 0.2 m), whatever the seed; same-step autoreset keeps going with a fresh episode.
    ended = np.zeros(3, int)
    straight = np.tile(np.array([1.0, 0.0], np.float32), (3, 1))
    for _ in range(150):
        obs, r, term, trunc, info = venv.step(straight)
        assert r.shape == (3,) and not trunc.any()
        if term.any():
            assert info["_final_obs"].tolist() == term.tolist()
            assert (obs["goal"][term, 0] != info["final_obs"]["goal"][term, 0]).all()  # a new episode
        ended += term
    assert (ended >= 1).all()


def test_lidar_noise_is_seeded_by_the_env_and_clipped():
    a = make_env("empty", batch_size=2, seed=4, lidar_noise_std=0.4).reset()["lidar"]
    b = make_env("empty", batch_size=2, seed=4, lidar_noise_std=0.4).reset()["lidar"]
    clean = make_env("empty", batch_size=2, seed=4, lidar_noise_std=0.0).reset()["lidar"]
    assert torch.equal(a, b) and not torch.equal(a, clean)
    assert (a >= 0).all() and (a <= 5.0).all()
    assert 0.2 < float((a - clean)[clean < 4.0].std()) < 0.6


def test_lidar_noise_alone_on_a_synthetic_tensordict():
    from tensordict import TensorDict

    t = LidarNoise(0.1, keep_clean_key="lidar_clean", seed=1)
    td = TensorDict({"lidar": torch.full((3, 64), 2.0)}, batch_size=[3])
    out = t(td.clone())
    assert torch.equal(out["lidar_clean"], td["lidar"]) and not torch.equal(out["lidar"], td["lidar"])
    assert torch.equal(LidarNoise(0.1, seed=1)(td.clone())["lidar"], out["lidar"])


def test_cli_map_show_and_demo(tmp_path, real_data):
    cli = [sys.executable, "-m", "trl_nav.cli"]
    out = subprocess.run([*cli, "map", "show", str(real_data / "maps" / "nav2_depot.yaml"), "--out",
                          str(tmp_path / "depot.png")], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "depot.png").stat().st_size > 1000
    out = subprocess.run([*cli, "demo", "--episodes", "4", "--gif", str(tmp_path / "demo.gif")], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "SR-CR-TR" in out.stdout and (tmp_path / "demo.gif").stat().st_size > 1000
    bad = subprocess.run([*cli, "map", "show", "building9"], cwd=ROOT, capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown map" in bad.stderr
