"""DDPG training: loss isolation, recipe smoke run, checkpoints, config validation, SIGKILL resume."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
import yaml
from torchrl.envs import TransformedEnv

from trl_nav.train.checkpoint import CheckpointError, atomic_torch_save, load_checkpoint
from trl_nav.train.config import TrainConfig
from trl_nav.train.ddpg import Trainer, export_policy, load_actor
from trl_nav.typed_config import ConfigError, from_dict, load_config

ROOT = Path(__file__).resolve().parents[1]

TINY = {
    "env": {"scenario": "empty", "batch_size": 4},
    "collector": {"total_frames": 1024, "frames_per_batch": 256, "init_random_frames": 256},
    "buffer": {"size": 10000, "batch_size": 32},
    "optim": {"updates_per_batch": 4},
    "eval": {"every_frames": 512, "episodes": 4},
    "logger": {"checkpoint_every_frames": 256, "log_every_frames": 256, "tensorboard": False},
}


def _tiny(tmp_path, **sections) -> TrainConfig:
    data = {k: dict(v) for k, v in TINY.items()}
    for k, v in sections.items():
        if isinstance(v, dict):
            data.setdefault(k, {}).update(v)
        else:
            data[k] = v
    data["logger"].setdefault("dir", str(tmp_path / "run"))
    return from_dict(TrainConfig, data)


def _filled_trainer(tmp_path) -> Trainer:
    tr = Trainer(_tiny(tmp_path))
    with torch.no_grad():
        td = tr.env.rollout(40, tr.explore, break_when_any_done=False)
    from trl_nav.train.ddpg import BUFFER_KEYS

    tr.buffer.extend(td.reshape(-1).select(*BUFFER_KEYS))
    return tr


def test_actor_and_critic_losses_touch_only_their_own_network(tmp_path):
    tr = _filled_trainer(tmp_path)
    batch = tr.buffer.sample()
    actor_p = list(tr.loss.actor_network_params.values(True, True))
    critic_p = list(tr.loss.value_network_params.values(True, True))
    tr.loss(batch.clone())["loss_actor"].backward()
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in actor_p)
    assert all(p.grad is None or p.grad.abs().sum() == 0 for p in critic_p)
    for p in actor_p:
        p.grad = None
    tr.loss(batch.clone())["loss_value"].backward()
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in critic_p)
    assert all(p.grad is None or p.grad.abs().sum() == 0 for p in actor_p)


def test_targets_move_only_on_update(tmp_path):
    tr = _filled_trainer(tmp_path)
    targets = [p.detach().clone() for p in tr.loss.target_value_network_params.values(True, True)]
    targets_a = [p.detach().clone() for p in tr.loss.target_actor_network_params.values(True, True)]
    out = tr.loss(tr.buffer.sample())
    (out["loss_actor"] + out["loss_value"]).backward()
    tr.opt_actor.step()
    tr.opt_critic.step()
    now = list(tr.loss.target_value_network_params.values(True, True))
    assert all(torch.equal(a, b) for a, b in zip(targets, now))
    tr.target_updater.step()
    now = list(tr.loss.target_value_network_params.values(True, True))
    now_a = list(tr.loss.target_actor_network_params.values(True, True))
    assert not all(torch.equal(a, b) for a, b in zip(targets, now))
    assert not all(torch.equal(a, b) for a, b in zip(targets_a, now_a))


def test_smoke_run_writes_and_reloads_checkpoint(tmp_path):
    tr = Trainer(_tiny(tmp_path))
    metrics = tr.train()
    assert tr.frames == 1024 and tr.updates > 0
    assert set(metrics) >= {"SR", "CR", "TR"}
    assert abs(metrics["SR"] + metrics["CR"] + metrics["TR"] - 100) < 1e-6
    ckpt = load_checkpoint(tr.run_dir / "checkpoint.pt")
    assert ckpt["frames"] == 1024 and ckpt["config"]["env"]["scenario"] == "empty"
    assert len(ckpt["git_commit"]) > 0
    small = export_policy(ckpt, tmp_path / "policy.pt")
    actor, cfg, _ = load_actor(small)
    td = tr.env.reset()
    assert torch.equal(actor(td.clone())["action"], tr.actor(td.clone())["action"])
    assert (tr.run_dir / "progress.csv").read_text().count("\n") >= 3
    best = load_checkpoint(tr.run_dir / "best.pt")  # the best evaluated policy so far
    assert best["history"][-1]["SR"] == max(h["SR"] for h in ckpt["history"])


def test_checkpoint_of_another_env_version_or_shape_fails(tmp_path):
    tr = Trainer(_tiny(tmp_path))
    sd = tr.state_dict()
    sd["env_version"] = "nav-v0"
    atomic_torch_save(sd, tmp_path / "old.pt")
    with pytest.raises(CheckpointError, match="env version"):
        load_checkpoint(tmp_path / "old.pt")
    sd = tr.state_dict()
    sd["config"]["network"]["actor_hidden"] = [32, 8, 8]
    atomic_torch_save(sd, tmp_path / "shape.pt")
    with pytest.raises(CheckpointError, match="do not match"):
        load_actor(tmp_path / "shape.pt")
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(CheckpointError, match="cannot be read"):
        load_checkpoint(tmp_path / "junk.pt")


def test_recipe_validation_names_the_key(tmp_path):
    recipe = ROOT / "recipes" / "train_ddpg.yaml"
    cfg = load_config(TrainConfig, recipe, ["reward.col=-80", "optim.gamma=0.98"])
    assert cfg.reward.col == -80.0 and cfg.optim.gamma == 0.98
    with pytest.raises(ConfigError, match="reward.colision"):
        load_config(TrainConfig, recipe, ["reward.colision=-80"])
    with pytest.raises(ConfigError, match="optim.updates_per_batch: expected an integer"):
        load_config(TrainConfig, recipe, ["optim.updates_per_batch=fast"])
    with pytest.raises(ConfigError, match="exploration"):
        load_config(TrainConfig, recipe, ["exploration.kind=boltzmann"])
    (tmp_path / "empty.yaml").write_text("\n")
    with pytest.raises(ConfigError, match="empty.yaml: the recipe is empty"):
        load_config(TrainConfig, tmp_path / "empty.yaml")
    (tmp_path / "defaults.yaml").write_text("{}\n")
    assert load_config(TrainConfig, tmp_path / "defaults.yaml") == TrainConfig()


def _children(pid: int) -> list[int]:
    """Pids of the live processes whose parent is ``pid`` (Linux /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                out.append(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.parametrize("workers", [{}, {"backend": "processes", "workers": 1, "sync": False}],
                         ids=["local", "processes"])
def test_sigkill_resume_continues_to_the_same_total(tmp_path, workers):
    """A run killed by SIGKILL resumes to its total; with worker processes none outlives the killed driver."""
    data = {k: dict(v) for k, v in TINY.items()}
    data["collector"] = {"total_frames": 8192, "frames_per_batch": 256, "init_random_frames": 256, **workers}
    data["logger"].update({"dir": str(tmp_path / "run"), "checkpoint_every_frames": 512})
    data["eval"] = {"every_frames": 100000, "episodes": 4}
    recipe = tmp_path / "r.yaml"
    recipe.write_text(yaml.safe_dump(data))
    cmd = [sys.executable, "-m", "trl_nav.cli", "train", str(recipe)]
    env = {**os.environ, "TQDM_DISABLE": "1"}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ckpt_path = tmp_path / "run" / "checkpoint.pt"
    deadline = time.time() + 240
    while time.time() < deadline and proc.poll() is None:
        if ckpt_path.exists() and load_checkpoint(ckpt_path)["frames"] >= 1024:
            break
        time.sleep(0.2)
    assert proc.poll() is None, "run finished before it could be killed"
    children = [c for c in _children(proc.pid) if "spawn_main" in Path(f"/proc/{c}/cmdline").read_text()]
    assert bool(children) == bool(workers)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 60
    while time.time() < deadline and any(_alive(c) for c in children):
        time.sleep(0.2)
    assert not any(_alive(c) for c in children), "a collector worker outlived its killed driver"
    before = load_checkpoint(ckpt_path)
    assert 1024 <= before["frames"] < 8192
    first = min(before["opt_critic"]["state"])
    step_before = before["opt_critic"]["state"][first]["step"]
    eps_before = before["noise"]["eps"]
    out = subprocess.run([*cmd, "--resume"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    after = load_checkpoint(ckpt_path)
    assert after["frames"] == 8192
    assert after["updates"] > before["updates"]
    assert after["opt_critic"]["state"][first]["step"] > step_before
    assert float(after["noise"]["eps"]) < float(eps_before)


@pytest.mark.slow
def test_learns_a_trivial_task(tmp_path):
    """Goal about 2 m away in the empty map, no obstacles nearby: ≥ 90 % success after a short run.

    Uses the shaped reward variant of the shipped recipe (progress reward, capped clearance)."""
    cfg = _tiny(tmp_path, env={"scenario": "empty", "batch_size": 16, "overrides": {"goal_dist_range": [1.9, 2.1]}},
                reward={"distg_mode": "delta", "distg": 8.0, "clear_cap_m": 0.5},
                collector={"total_frames": 61440, "frames_per_batch": 1024, "init_random_frames": 4096},
                optim={"updates_per_batch": 256}, buffer={"batch_size": 64},
                exploration={"annealing_frames": 40000}, eval={"every_frames": 61440, "episodes": 100})
    metrics = Trainer(cfg).train()
    assert metrics["SR"] >= 90.0, metrics


def test_shipped_policy_loads_and_matches_its_recipe():
    from trl_nav.typed_config import to_dict

    # The shipped policy: recipes/train_ddpg.yaml from random weights, stopped at the recipe's total_frames.
    actor, cfg, ckpt = load_actor(ROOT / "checkpoints" / "op_ddpg.pt")
    recipe = load_config(TrainConfig, ROOT / "recipes" / "train_ddpg.yaml")
    assert recipe.init_from is None and cfg.init_from is None and "init_source" not in ckpt
    assert ckpt["frames"] == recipe.collector.total_frames
    a, b = to_dict(recipe), to_dict(cfg)
    # Where the run wrote and how long it was scheduled to run are not the recipe: it was stopped.
    a["logger"]["dir"] = b["logger"]["dir"] = None
    a["collector"]["total_frames"] = b["collector"]["total_frames"] = None
    assert a == b  # the shipped policy is reproducible from its recipe
    assert ckpt["metrics"] == ckpt["history"][-1]  # the weights of the run's last evaluation, with its metrics
    # The policy shipped before (stage 4) and the init weights of each of its stages ship too.
    _, cfg4, _ = load_actor(ROOT / "checkpoints" / "op_ddpg_stage4.pt")
    r4 = to_dict(load_config(TrainConfig, ROOT / "recipes" / "finetune_ddpg_geodesic_inflated.yaml"))
    c4 = to_dict(cfg4)
    assert (ROOT / r4["init_from"]).exists() and c4["init_from"]
    r4["logger"]["dir"] = c4["logger"]["dir"] = r4["init_from"] = c4["init_from"] = None
    assert r4 == c4
    for stage, state in (("finetune_ddpg_geodesic_inflated.yaml", "op_ddpg_nstep10_resume.pt"),
                         ("finetune_ddpg_nstep10.yaml", "op_ddpg_nstep5_resume.pt"),
                         ("finetune_ddpg_nstep.yaml", "op_ddpg_v1_resume.pt")):
        assert load_config(TrainConfig, ROOT / "recipes" / stage).init_from == f"checkpoints/{state}"
        load_checkpoint(ROOT / "checkpoints" / state)


def test_two_core_policy_loads_and_matches_its_recipe():
    """``checkpoints/op_ddpg_fast.pt``: ``recipes/train_ddpg_fast.yaml`` run to its total (the shipped run's
    frames and updates), with the metrics of its last evaluation."""
    from trl_nav.typed_config import to_dict

    _, cfg, ckpt = load_actor(ROOT / "checkpoints" / "op_ddpg_fast.pt")
    recipe = load_config(TrainConfig, ROOT / "recipes" / "train_ddpg_fast.yaml")
    shipped = load_actor(ROOT / "checkpoints" / "op_ddpg.pt")[2]
    assert ckpt["frames"] == recipe.collector.total_frames == shipped["frames"]
    assert ckpt["updates"] == shipped["updates"] and cfg.init_from is None
    a, b = to_dict(recipe), to_dict(cfg)
    a["logger"]["dir"] = b["logger"]["dir"] = None
    assert a == b
    assert ckpt["metrics"] == ckpt["history"][-1] and ckpt["history"][-1]["frames"] == ckpt["frames"]


def test_furnished_pool_policy_loads_and_matches_its_recipe():
    """``checkpoints/op_ddpg_furnished.pt`` (not shipped): ``recipes/train_ddpg_furnished.yaml`` from random weights
    to its total, the shipped run's frames and updates, with the metrics of its last evaluation."""
    from trl_nav.typed_config import to_dict

    _, cfg, ckpt = load_actor(ROOT / "checkpoints" / "op_ddpg_furnished.pt")
    recipe = load_config(TrainConfig, ROOT / "recipes" / "train_ddpg_furnished.yaml")
    shipped = load_actor(ROOT / "checkpoints" / "op_ddpg.pt")[2]
    assert ckpt["frames"] == recipe.collector.total_frames == shipped["frames"] and cfg.init_from is None
    assert ckpt["updates"] == shipped["updates"]
    assert to_dict(recipe) == to_dict(cfg)
    assert ckpt["metrics"] == ckpt["history"][-1] and ckpt["history"][-1]["frames"] == ckpt["frames"]


def test_crowd_trained_policy_loads_and_matches_its_recipe():
    from trl_nav.typed_config import to_dict

    actor, cfg, ckpt = load_actor(ROOT / "checkpoints" / "op_ddpg_crowd.pt")
    recipe = load_config(TrainConfig, ROOT / "recipes" / "train_ddpg_crowd.yaml")
    assert ckpt["frames"] == recipe.collector.total_frames and cfg.init_from is None
    a, b = to_dict(recipe), to_dict(cfg)
    a["logger"]["dir"] = b["logger"]["dir"] = None
    # The recipe pins the blind pedestrians it was trained among (the default then; robot-aware since, SPEC O-17)
    assert a["env"]["overrides"].pop("agents_see_robot") is False and "agents_see_robot" not in b["env"]["overrides"]
    assert a == b
    assert list(cfg.env.overrides["agent_density_range"]) == [0.0, 15.0] and cfg.env.overrides["num_agents"] == 40
    # the same recipe as the shipped policy's, but for the crowd and the run's length
    shipped = to_dict(load_config(TrainConfig, ROOT / "recipes" / "train_ddpg.yaml"))
    for k in ("agent_model", "num_agents", "agent_density_range"):
        a["env"]["overrides"].pop(k)
    a["collector"]["total_frames"] = shipped["collector"]["total_frames"]
    shipped["logger"]["dir"] = None
    assert a == shipped


def test_resume_accepts_a_new_run_folder_and_refuses_a_changed_recipe(tmp_path):
    from trl_nav.train.ddpg import resume_or_start

    tr = Trainer(_tiny(tmp_path))
    tr.frames = 512
    (tmp_path / "moved").mkdir()
    atomic_torch_save(tr.state_dict(), tmp_path / "moved" / "checkpoint.pt")
    cfg = _tiny(tmp_path, logger={"dir": str(tmp_path / "moved")})
    assert resume_or_start(cfg, True).frames == 512
    changed = _tiny(tmp_path, logger={"dir": str(tmp_path / "moved")}, reward={"col": -80.0})
    with pytest.raises(CheckpointError, match="recipe differs"):
        resume_or_start(changed, True)


def test_nstep_targets_end_at_terminals_and_bootstrap_truncations():
    from tensordict import TensorDict

    from trl_nav.train.nstep import NStepTargets

    t = 8
    term = torch.zeros(2, t, 1, dtype=torch.bool)
    term[0, 3] = True  # collision / goal after step 3 of row 0
    trunc = torch.zeros(2, t, 1, dtype=torch.bool)
    trunc[0, 6] = True  # timeout after step 6 of row 0
    obs = torch.arange(t, dtype=torch.float32).expand(2, t).unsqueeze(-1)
    nxt = TensorDict({"obs": obs + 1, "reward": torch.ones(2, t, 1), "done": term | trunc, "terminated": term,
                      "truncated": trunc}, [2, t])
    td = TensorDict({"obs": obs, "next": nxt}, [2, t])
    out = NStepTargets(gamma=0.5, n_steps=3)(td)
    row = {k: out[k][0].view(-1).tolist() for k in [("next", "obs"), ("next", "reward"), ("next", "terminated"),
                                                      ("next", "truncated"), "steps_to_next_obs"]}
    assert row["steps_to_next_obs"] == [3, 3, 2, 1, 3, 2, 1, 1]
    assert row[("next", "obs")] == [3, 4, 4, 4, 7, 7, 7, 8]
    assert row[("next", "reward")] == [1.75, 1.75, 1.5, 1.0, 1.75, 1.5, 1.0, 1.0]
    # Windows reaching the terminal step carry its flag (torchrl's MultiStep alone leaves them False).
    assert row[("next", "terminated")] == [False, True, True, True, False, False, False, False]
    assert row[("next", "truncated")] == [False, False, False, False, True, True, True, False]
    # Row 1 has no episode end: only the batch end shortens the windows.
    assert out["steps_to_next_obs"][1].view(-1).tolist() == [3, 3, 3, 3, 3, 3, 2, 1]
    assert not out["next", "terminated"][1].any()
    assert NStepTargets(0.5, 1)(td) is td
    with pytest.raises(ValueError, match="n_steps"):
        NStepTargets(0.5, 0)


def test_nstep_run_and_init_from_a_run_or_a_shipped_policy(tmp_path):
    src = Trainer(_tiny(tmp_path / "a"))
    src.train()
    src_ckpt = src.run_dir / "checkpoint.pt"
    shipped = export_policy(src.state_dict(), tmp_path / "policy.pt")
    # From a resumable checkpoint: actor, critic and targets are copied; frames start at 0.
    tr = Trainer(_tiny(tmp_path / "b", optim={"n_steps": 4}, init_from=str(src_ckpt)))
    for a, b in zip(tr.loss.state_dict().values(), src.loss.state_dict().values()):
        assert torch.equal(a, b)
    assert tr.frames == 0
    assert tr.state_dict()["init_source"]["frames"] == src.frames  # provenance travels with the new run
    tr.train()
    assert tr.frames >= 1024 and tr.updates > 0
    sample = tr.buffer.sample()
    assert int(sample["steps_to_next_obs"].max()) <= 4 and int(sample["steps_to_next_obs"].max()) > 1
    # From a shipped policy: the actor (and its target) are copied, the critic starts fresh.
    tr2 = Trainer(_tiny(tmp_path / "c", init_from=str(shipped)))
    for a, b in zip(tr2.actor.state_dict().values(), src.actor.state_dict().values()):
        assert torch.equal(a, b)
    tgt = tr2.loss.target_actor_network_params.flatten_keys()
    src_act = src.loss.actor_network_params.flatten_keys()
    assert all(torch.equal(tgt[k], src_act[k]) for k in src_act.keys())
    # A network of another width fails with the file named.
    with pytest.raises(CheckpointError, match="init_from .*policy.pt"):
        Trainer(_tiny(tmp_path / "d", network={"actor_hidden": [32, 8, 8]}, init_from=str(shipped)))


def test_init_from_a_single_frame_run_widens_to_a_history_only_when_asked(tmp_path):
    src = ROOT / "checkpoints" / "op_ddpg_resume.pt"  # θ_n = 1: actor, critic and targets
    with pytest.raises(CheckpointError, match=r"θ_n = 1 frames, this recipe's env.history is 3; set init_widen"):
        Trainer(_tiny(tmp_path / "a", env={"history": 3}, init_from=str(src)))
    tr = Trainer(_tiny(tmp_path / "b", env={"history": 3}, init_from=str(src), init_widen_history=True))
    one = Trainer(_tiny(tmp_path / "c", init_from=str(src)))
    td = tr.env.reset()
    assert td["lidar"].shape == (4, 192) and td["goal"].shape == (4, 6)
    old = td.clone()
    old["lidar"][:, :128] = torch.rand(4, 128) * 5  # the older frames: anything, they start at zero weight
    old["goal"][:, :4] = torch.rand(4, 4)
    newest = td.empty()
    newest["lidar"], newest["goal"] = td["lidar"][:, -64:], td["goal"][:, -2:]
    with torch.no_grad():
        a3, a1 = tr.actor(old.clone())["action"], one.actor(newest.clone())["action"]
        torch.testing.assert_close(a3, a1)  # the widened policy is the source's, on its newest frame
        old["action"] = newest["action"] = a1
        q3 = tr.critic(old.clone())["state_action_value"]
        q1 = one.critic(newest.clone())["state_action_value"]
        torch.testing.assert_close(q3, q1)
    # The critic and its target are widened, the older frames at zero.
    onl, tgt = tr.loss.value_network_params.flatten_keys(), tr.loss.target_value_network_params.flatten_keys()
    w = "module.obs_tower.0.weight"
    assert onl[w].shape == (84, 198) and torch.equal(onl[w][:, :128], torch.zeros(84, 128))
    assert tgt[w].shape == (84, 198) and torch.equal(tgt[w][:, :128], torch.zeros(84, 128))
    # A θ_n = 3 run's checkpoint does not start a θ_n = 1 recipe, widening or not.
    atomic_torch_save(tr.state_dict(), tmp_path / "wide.pt")
    with pytest.raises(CheckpointError, match="more than this recipe's env.history 1"):
        Trainer(_tiny(tmp_path / "e", init_from=str(tmp_path / "wide.pt"), init_widen_history=True))


def test_fused_adam_matches_the_per_parameter_loop_on_a_fixed_batch(tmp_path):
    from trl_nav.train.ddpg import BUFFER_KEYS

    runs = {}
    for fused in (False, True):
        torch.manual_seed(0)
        tr = Trainer(_tiny(tmp_path / str(fused), optim={"updates_per_batch": 4, "fused": fused}))
        assert tr.opt_critic.defaults["fused"] is (True if fused else None)
        with torch.no_grad():
            td = tr.env.rollout(40, tr.explore, break_when_any_done=False)
        tr.buffer.extend(td.reshape(-1).select(*BUFFER_KEYS))
        torch.manual_seed(1)  # the same sampled batches for both
        stats = tr.update(5)
        runs[fused] = (stats, {k: v.detach().clone() for k, v in tr.loss.state_dict().items()})
    (s0, w0), (s1, w1) = runs[False], runs[True]
    assert float(s0["loss_value"]) == pytest.approx(float(s1["loss_value"]), rel=1e-4)
    assert float(s0["loss_actor"]) == pytest.approx(float(s1["loss_actor"]), rel=1e-4)
    assert w0.keys() == w1.keys()
    assert all(torch.allclose(w0[k], w1[k], atol=1e-5) for k in w0)


def test_recipe_noise_defaults_are_the_env_s_own():
    """One place for the env's defaults: a recipe that sets no noise gets NavEnvConfig's and make_env's."""
    from trl_nav.envs.config import NavEnvConfig
    from trl_nav.envs.scenarios import WRAPPER_OPTIONS, scenario_config
    from trl_nav.train.config import EnvSection, TrainConfig

    cfg = TrainConfig()
    opts = cfg.env_options()
    assert not {"lidar_noise_std", "actuator_noise_std", "goal_noise_std"} & set(opts)
    env_cfg, wrapper = scenario_config(cfg.env.scenario, **opts)
    assert env_cfg.actuator_noise_std == NavEnvConfig().actuator_noise_std
    assert env_cfg.goal_noise_std == NavEnvConfig().goal_noise_std
    assert wrapper["lidar_noise_std"] == WRAPPER_OPTIONS["lidar_noise_std"]
    set_cfg = TrainConfig(env=EnvSection(actuator_noise_std=0.1, goal_noise_std=(0.1, 0.1), lidar_noise_std=0.2))
    env_cfg, wrapper = scenario_config("train", **set_cfg.env_options())
    assert env_cfg.actuator_noise_std == 0.1 and env_cfg.goal_noise_std == (0.1, 0.1)
    assert wrapper["lidar_noise_std"] == 0.2


def test_loading_a_policy_needs_no_trainer():
    """trl_nav.train.policy loads the shipped actor without importing the trainer (TorchRL's collectors and
    losses) and without building an env."""
    import subprocess
    import sys

    code = ("import sys; import trl_nav.envs.nav_env as ne\n"
            "def boom(*a, **k): raise AssertionError('an env was built')\n"
            "ne.NavEnv.__init__ = boom\n"
            "from trl_nav.train.policy import load_actor\n"
            "actor, cfg, _ = load_actor('checkpoints/op_ddpg.pt')\n"
            "heavy = [m for m in ('torchrl.collectors', 'torchrl.objectives', 'trl_nav.train.ddpg')\n"
            "         if m in sys.modules]\n"
            "assert not heavy, heavy; print(cfg.env.scenario)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1])
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "mixed"


def _tiny_sweep(tmp_path, grid):
    import yaml

    from trl_nav.train.sweep import load_sweep

    root = Path(__file__).resolve().parents[1]
    recipe = {"name": "tiny", "base": str(root / "recipes" / "train_ddpg.yaml"), "out": str(tmp_path / "sweep"),
              "grid": grid, "seeds": [0],
              "overrides": ["env.scenario=train", "env.batch_size=2", "env.curriculum=[]",
                            "collector.total_frames=512", "collector.frames_per_batch=256",
                            "collector.init_random_frames=256", "buffer.batch_size=32", "optim.updates_per_batch=4",
                            "eval.every_frames=512", "eval.episodes=2", "logger.tensorboard=false",
                            "logger.checkpoint_every_frames=256", "logger.log_every_frames=256"]}
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(recipe))
    return load_sweep(path)


def test_sweep_runs_every_grid_point_once_and_resumes(tmp_path):
    from trl_nav.train.sweep import run_sweep, runs

    sweep = _tiny_sweep(tmp_path, {"reward.col": [-40.0, -80.0]})
    assert [n for n, _ in runs(sweep)] == ["reward.col=-40.0,seed=0", "reward.col=-80.0,seed=0"]
    res = run_sweep(sweep)
    assert len(res["runs"]) == 2 and all(r["frames"] == 512 and r["last_eval"] for r in res["runs"].values())
    table = (tmp_path / "sweep" / "table.md").read_text()
    assert "| -40.0 | 0 | 512 |" in table and "| -80.0 | 0 | 512 |" in table
    # The two runs differ only by the swept weight
    cfgs = [json.loads((tmp_path / "sweep" / n / "summary.json").read_text())["overrides"] for n, _ in runs(sweep)]
    assert cfgs == [["reward.col=-40.0", "seed=0"], ["reward.col=-80.0", "seed=0"]]
    # Finished runs are not run again (their checkpoints are untouched)
    ck = tmp_path / "sweep" / "reward.col=-40.0,seed=0" / "checkpoint.pt"
    before = ck.stat().st_mtime_ns
    run_sweep(sweep)
    assert ck.stat().st_mtime_ns == before


def test_sweep_refuses_a_bad_grid_key_before_running(tmp_path):
    from trl_nav.typed_config import ConfigError

    with pytest.raises(ConfigError, match="reward.bogus"):
        _tiny_sweep(tmp_path, {"reward.bogus": [1.0]})
    assert not (tmp_path / "sweep").exists()


def test_ray_recipe_is_the_shipped_recipe_collected_on_ray():
    from trl_nav.typed_config import to_dict

    ray_cfg = to_dict(load_config(TrainConfig, ROOT / "recipes" / "train_ddpg_ray.yaml"))
    shipped = to_dict(load_config(TrainConfig, ROOT / "recipes" / "train_ddpg.yaml"))
    assert ray_cfg["collector"]["backend"] == "ray" and ray_cfg["collector"]["workers"] == 2
    for k in ("backend", "workers", "ray_address", "sync"):
        ray_cfg["collector"][k] = shipped["collector"][k]
    ray_cfg["logger"]["dir"] = shipped["logger"]["dir"]
    assert ray_cfg == shipped


def test_fast_recipe_is_the_shipped_recipe_with_a_collector_process_and_the_compiled_learner():
    from trl_nav.typed_config import to_dict

    fast = to_dict(load_config(TrainConfig, ROOT / "recipes" / "train_ddpg_fast.yaml"))
    shipped = to_dict(load_config(TrainConfig, ROOT / "recipes" / "train_ddpg.yaml"))
    assert fast["collector"]["backend"] == "processes" and fast["collector"]["workers"] == 1
    assert fast["collector"]["sync"] is False and fast["optim"]["compile"] is True
    for k in ("backend", "workers", "sync"):
        fast["collector"][k] = shipped["collector"][k]
    fast["optim"]["compile"] = shipped["optim"]["compile"]
    fast["logger"]["dir"] = shipped["logger"]["dir"]
    assert fast == shipped


def test_furnished_recipes_add_the_sixth_kind_of_plan_and_change_nothing_else():
    """recipes/train_ddpg_furnished.yaml is the 2-core shipped recipe, and finetune_ddpg_furnished.yaml the crowd
    fine-tune without its crowd, both on a pool with furnished rooms (six kinds, six plans each)."""
    from trl_nav.typed_config import to_dict

    for name, ref_name, drop in (("train_ddpg_furnished.yaml", "train_ddpg_fast.yaml", ()),
                                 ("finetune_ddpg_furnished.yaml", "finetune_ddpg_crowd.yaml",
                                  ("agent_model", "num_agents", "agent_density_range", "agents_see_robot_p"))):
        cfg = to_dict(load_config(TrainConfig, ROOT / "recipes" / name))
        ref = to_dict(load_config(TrainConfig, ROOT / "recipes" / ref_name))
        ov = cfg["env"]["overrides"]
        assert ov.pop("procedural_maps") == 36 and ov.pop("procedural_kinds")[-1] == "furnished"
        for k in drop:
            ref["env"]["overrides"].pop(k)
        cfg["logger"]["dir"] = ref["logger"]["dir"]
        assert cfg == ref, name


def test_path_recipe_is_the_shipped_recipe_with_the_path_goal():
    from trl_nav.typed_config import to_dict

    path_cfg = to_dict(load_config(TrainConfig, ROOT / "recipes" / "train_ddpg_path.yaml"))
    shipped = to_dict(load_config(TrainConfig, ROOT / "recipes" / "train_ddpg.yaml"))
    assert path_cfg["env"]["global_path"] == {} and shipped["env"]["global_path"] is None
    path_cfg["env"]["global_path"] = None
    path_cfg["logger"]["dir"] = shipped["logger"]["dir"]  # where it writes; the frame budget is the same
    assert path_cfg == shipped


def test_crowd_finetune_recipe_is_the_path_finetune_among_people_with_the_fast_learner():
    """recipes/finetune_ddpg_crowd.yaml: the path fine-tune's schedule from the shipped policy, without the path,
    with the crowd of the crowd-training recipe of which a random half of the episodes see the robot, collected by
    one worker while the compiled learner updates."""
    from trl_nav.typed_config import to_dict

    crowd = to_dict(load_config(TrainConfig, ROOT / "recipes" / "finetune_ddpg_crowd.yaml"))
    path_ft = to_dict(load_config(TrainConfig, ROOT / "recipes" / "finetune_ddpg_path.yaml"))
    trained = to_dict(load_config(TrainConfig, ROOT / "recipes" / "train_ddpg_crowd.yaml"))
    ov = crowd["env"]["overrides"]
    assert ov.pop("agents_see_robot_p") == 0.5
    for k in ("agent_model", "num_agents", "agent_density_range"):
        assert ov.pop(k) == trained["env"]["overrides"][k]
    assert crowd["collector"]["backend"] == "processes" and crowd["optim"]["compile"] is True
    for k in ("backend", "workers", "sync"):
        crowd["collector"][k] = path_ft["collector"][k]
    crowd["optim"]["compile"] = path_ft["optim"]["compile"]
    crowd["env"]["global_path"] = path_ft["env"]["global_path"]
    crowd["logger"]["dir"] = path_ft["logger"]["dir"]
    assert crowd == path_ft


@pytest.mark.parametrize("collector, match", [
    ({"backend": "spark"}, "collector.backend must be 'local', 'processes' or 'ray'"),
    ({"workers": 2}, "unless collector.backend is 'processes' or 'ray'"),
    ({"sync": False}, "unless collector.backend is 'processes' or 'ray'"),
    ({"backend": "processes", "ray_address": "auto"}, "collector.ray_address must be null unless"),
    ({"backend": "processes", "workers": 3}, "a multiple of collector.workers = 3"),
    ({"backend": "ray", "workers": 3}, "collector.frames_per_batch must be a multiple of collector.workers = 3"),
    ({"backend": "ray", "workers": 2, "frames_per_batch": 260}, "a multiple of env.batch_size = 4"),
    ({"backend": "ray", "workers": 0}, "collector.workers must be an integer >= 1"),
])
def test_collector_backend_is_validated(tmp_path, collector, match):
    with pytest.raises(ConfigError, match=match):
        _tiny(tmp_path, collector=collector)


def test_compiled_learner_matches_eager_on_a_fixed_batch(tmp_path):
    """``optim.compile``: the same losses and weights as the eager learner (float tolerance) from the same
    batches, and a checkpoint the eager learner loads."""
    from trl_nav.train.ddpg import BUFFER_KEYS

    runs = {}
    for compiled in (False, True):
        torch.manual_seed(0)
        tr = Trainer(_tiny(tmp_path / str(compiled), optim={"updates_per_batch": 4, "compile": compiled}))
        with torch.no_grad():
            td = tr.env.rollout(40, tr.explore, break_when_any_done=False)
        tr.buffer.extend(td.reshape(-1).select(*BUFFER_KEYS))
        torch.manual_seed(1)  # the same sampled batches for both
        stats = tr.update(4)
        runs[compiled] = (stats, {k: v.detach().clone() for k, v in tr.loss.state_dict().items()}, tr)
    (s0, w0, eager), (s1, w1, comp) = runs[False], runs[True]
    for k in ("loss_value", "loss_actor"):
        assert float(s0[k]) == pytest.approx(float(s1[k]), rel=1e-4, abs=1e-6)
    assert w0.keys() == w1.keys() and all(torch.allclose(w0[k], w1[k], atol=1e-5) for k in w0)
    eager.load_state_dict(comp.state_dict())  # checkpoints are interchangeable


def test_cuda_graphs_need_a_cuda_device_and_the_fused_adam(tmp_path):
    """``optim.cudagraphs`` is refused on a CPU recipe, and without ``optim.fused``, before anything runs (the case
    on CUDA: tests/test_cuda.py)."""
    from trl_nav.typed_config import ConfigError

    with pytest.raises(ConfigError, match="optim.cudagraphs.*device is 'cpu'"):
        _tiny(tmp_path, optim={"cudagraphs": True})
    with pytest.raises(ConfigError, match="optim.cudagraphs.*optim.fused"):
        _tiny(tmp_path, device="cuda", optim={"cudagraphs": True, "fused": False})


def train_on_workers(tmp_path, collector: dict, twice: bool) -> None:
    """A tiny run of 1,024 frames collected by ``collector`` (a ``processes`` or ``ray`` section) with a
    two-stage curriculum: its frames, updates, evaluations, progress rows and checkpoint are the recipe's, and
    with ``twice`` a second run from the same seed gives the same weights, bit for bit."""
    cfg = _tiny(tmp_path, collector={**collector, "total_frames": 1024},
                env={"curriculum": [[0, 1.5, 3.0], [512, 3.0, 6.0]]})
    tr = Trainer(cfg)
    tr.train()
    assert tr.frames == 1024 and tr.updates == tr.scheduled_updates(1024) > 0
    assert tr._stage == (3.0, 6.0)
    ckpt = load_checkpoint(tmp_path / "run" / "checkpoint.pt")
    assert ckpt["frames"] == 1024 and ckpt["config"]["collector"]["backend"] == collector["backend"]
    assert [h["frames"] for h in ckpt["history"]] == [512, 1024]
    rows = (tmp_path / "run" / "progress.csv").read_text().splitlines()
    assert [int(r.split(",")[0]) for r in rows[1:]] == [256, 512, 768, 1024]
    if twice:
        again = Trainer(cfg, tmp_path / "again")
        again.train()
        for (n, p), (_, q) in zip(tr.actor.named_parameters(), again.actor.named_parameters(), strict=True):
            assert torch.equal(p, q), n


@pytest.mark.parametrize("sync, workers", [(True, 2), (False, 1)])
def test_training_collects_in_worker_processes(tmp_path, sync, workers):
    """``collector.backend: processes``: TorchRL's multi-process collectors (sync: each batch an equal share of
    every worker's frames; async: one worker collects while the learner updates). The run's frames, updates,
    evaluations and checkpoint are the recipe's, the curriculum reached the workers' envs, and a sync run is
    the same bit for bit with the same seed."""
    train_on_workers(tmp_path, {"backend": "processes", "workers": workers, "sync": sync}, twice=sync)


def test_worker_processes_get_the_weights_noise_scale_and_curriculum(tmp_path):
    from trl_nav.train.collection import make_collector

    cfg = _tiny(tmp_path, collector={"backend": "processes", "workers": 1, "sync": False, "init_random_frames": 0},
                env={"curriculum": [[0, 1.5, 3.0], [512, 4.0, 4.5]]})
    tr = Trainer(cfg)
    col = make_collector(cfg, tr.env, tr.explore, 1024, 0)
    try:
        it = iter(col)
        before = next(it)["action"]
        with torch.no_grad():  # a constant actor (tanh(0): the middle of the action box) and no noise
            for p in tr.actor.parameters():
                p.zero_()
        tr.noise.eps.fill_(0.0)
        next(it)  # collected while the weights changed (shared memory on CPU; update_at_each_batch elsewhere)
        after = next(it)["action"].reshape(-1, 2)
        assert before.reshape(-1, 2).std(0).sum() > 0.1
        space = tr.env.action_spec_unbatched.space
        mid = (space.low + space.high) / 2
        assert torch.allclose(after, mid.expand_as(after), atol=1e-6)
        next(it)
        # The worker set its env's range itself at 512 frames (a message during a batch would drop it).
        assert col.get_distant_attr("env.base_env.goals.dist_range") == [(4.0, 4.5)]
    finally:
        col.shutdown()


@pytest.mark.parametrize("workers, share, start, switches", [
    (1, 64, 0, {0: (1.5, 3.0), 128: (3.0, 6.0), 192: (3.0, 6.0), 256: (5.0, 10.0)}),
    (2, 64, 0, {0: (1.5, 3.0), 64: (3.0, 6.0), 128: (5.0, 10.0)}),
    (1, 64, 256, {0: (5.0, 10.0)}),
])
def test_goal_curriculum_follows_the_run_frames_a_worker_infers(workers, share, start, switches):
    """:class:`GoalCurriculum`: the stage of ``start + workers x (frames this worker collected)``, applied
    between the worker's batches of ``share`` frames (as the learner applies it between batches)."""
    from trl_nav.envs.scenarios import make_env
    from trl_nav.train.collection import GoalCurriculum

    curriculum = GoalCurriculum([[0, 1.5, 3.0], [128, 3.0, 6.0], [256, 5.0, 10.0]], start, workers, share)
    env = TransformedEnv(make_env("empty", batch_size=4, seed=0), curriculum)
    curriculum.set_stage()
    td = env.reset()
    seen = {}
    for step in range(80):
        frames = step * 4
        if frames in switches:
            seen[frames] = env.base_env.goals.dist_range
        td = env.step_and_maybe_reset(td.set("action", torch.zeros(4, 2)))[1]
    assert seen == switches
