"""Exported actors load in a fresh process with only torch (or onnxruntime) and match the eager actor."""

import subprocess
import sys
import textwrap

import pytest
import torch

from trl_nav.io.export import export_actor
from trl_nav.train.config import TrainConfig
from trl_nav.train.ddpg import Trainer, export_policy, load_actor
from trl_nav.typed_config import from_dict


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("exp")
    cfg = from_dict(TrainConfig, {"env": {"scenario": "train", "batch_size": 2},
                                  "logger": {"dir": str(tmp / "run"), "tensorboard": False}})
    tr = Trainer(cfg)
    with torch.no_grad():  # perturb the weights so the test does not pass on an all-default net
        for p in tr.actor.parameters():
            p.add_(0.05 * torch.randn(p.shape))
    return export_policy(tr.state_dict(), tmp / "policy.pt"), tmp


def _recorded_obs(tmp, actor):
    from trl_nav import make_env

    env = make_env("train", batch_size=8, seed=3)
    td = env.rollout(5, actor, break_when_any_done=False)
    obs = torch.cat((td["lidar"].reshape(-1, 64), td["goal"].reshape(-1, 2)), -1)
    with torch.no_grad():
        ref = actor(td.reshape(-1).select("lidar", "goal"))["action"]
    torch.save({"obs": obs.contiguous(), "ref": ref.contiguous()}, tmp / "obs.pt")
    return ref


@pytest.mark.parametrize("fmt", ["torchscript", "export", "onnx"])
def test_export_matches_eager_in_a_fresh_process(checkpoint, fmt):
    if fmt == "onnx":
        pytest.importorskip("onnxruntime")
    ckpt, tmp = checkpoint
    actor, _, _ = load_actor(ckpt)
    ref = _recorded_obs(tmp, actor)
    out = tmp / f"actor.{fmt}"
    path, side = export_actor(ckpt, fmt, out)
    assert side.exists()
    loader = {
        "torchscript": "m = torch.jit.load(sys.argv[1]); act = m(obs)",
        "export": "m = torch.export.load(sys.argv[1]).module(); act = m(obs)",
        "onnx": ("import onnxruntime as ort; s = ort.InferenceSession(sys.argv[1]); "
                 "act = torch.from_numpy(s.run(None, {'obs': obs.numpy()})[0])"),
    }[fmt]
    code = textwrap.dedent(f"""
        import sys, torch
        d = torch.load(sys.argv[2], weights_only=True)
        obs = d["obs"]
        {loader}
        torch.save(act, sys.argv[3])
        assert not any(m.startswith("trl_nav") or m.startswith("torchrl") for m in sys.modules), "imported trl_nav"
    """)
    res = subprocess.run([sys.executable, "-c", code, str(path), str(tmp / "obs.pt"), str(tmp / f"{fmt}_out.pt")],
                         capture_output=True, text=True, cwd=tmp, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    got = torch.load(tmp / f"{fmt}_out.pt", weights_only=True)
    if fmt == "onnx":
        assert torch.allclose(got, ref, atol=1e-5)
    else:
        assert torch.equal(got, ref)


def test_export_rejects_unknown_format(checkpoint, tmp_path):
    with pytest.raises(ValueError, match="--format must be one of"):
        export_actor(checkpoint[0], "tflite", tmp_path / "x")


def test_pipeline_export_equals_the_eager_transform_stack(checkpoint):
    from trl_nav import make_env
    from trl_nav.io.export import export_pipeline
    from trl_nav.transforms import PedestrianPropagation, SocialForceDelta

    ckpt, tmp = checkpoint
    actor, _, _ = load_actor(ckpt)
    path, side = export_pipeline(ckpt, tmp / "pipe.ts")
    env = make_env("empty_ed_35", batch_size=16, seed=2, num_agents=20)
    td = env.rollout(6, actor, break_when_any_done=False)[:, -1]  # recorded observations with people around
    assert td["agents", "mask"].any()
    with torch.no_grad():
        eager = PedestrianPropagation()(td.clone())
        eager = actor(eager)
        eager = SocialForceDelta().inv(eager)["action"]
    inputs = [td["lidar"], td["goal"], td["agents", "rel_pos"], td["agents", "rel_vel"], td["agents", "mask"],
              td["robot_vel"]]
    torch.save(dict(zip(("scan", "goal", "rel_pos", "rel_vel", "mask", "robot_vel"), inputs)), tmp / "pin.pt")
    code = textwrap.dedent("""
        import sys, torch
        d = torch.load(sys.argv[2], weights_only=True)
        m = torch.jit.load(sys.argv[1])
        out = m(d["scan"], d["goal"], d["rel_pos"], d["rel_vel"], d["mask"], d["robot_vel"])
        torch.save(out, sys.argv[3])
    """)
    res = subprocess.run([sys.executable, "-c", code, str(path), str(tmp / "pin.pt"), str(tmp / "pout.pt")],
                         capture_output=True, text=True, cwd=tmp, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    assert torch.equal(torch.load(tmp / "pout.pt", weights_only=True), eager)


def test_pipeline_export_of_an_evaluated_model_equals_its_transforms(checkpoint, tmp_path):
    """``trl-nav export --pipeline --model-from RECIPE MODEL``: the pipeline runs that model's obstacle term and APP
    noise gate (the sidecar says so) and equals the eager transforms with those options, on noisy observations with
    people around; a model with stages the pipeline cannot hold is refused before anything is written."""
    import json

    import yaml

    from trl_nav import make_env
    from trl_nav.cli import main
    from trl_nav.sim.geometry import scan_noise
    from trl_nav.transforms import CollisionMonitor, PedestrianPropagation, SocialForceDelta

    ckpt, _ = checkpoint
    sfm = {"obstacle_a": 8.0, "obstacle_b": 0.4, "obstacle_d_max": 1.0}
    recipe = {"name": "pipe", "episodes": 1, "seed": 0, "trackers": ["gt"],
              "scenarios": {"e": {"scenario": "empty_ed_35"}},
              "models": {"APP (gated)": {"strategy": ["app", "sfm_delta", "collision_monitor"],
                                         "checkpoint": str(ckpt),
                                         "params": {"sfm_delta": sfm, "app": {"max_noise_m": 0.3},
                                                    "collision_monitor": {"time_before_collision_s": 1.5}}},
                         "APP+AT": {"strategy": "app_at", "checkpoint": str(ckpt)}}}
    rp = tmp_path / "r.yaml"
    rp.write_text(yaml.safe_dump(recipe))
    with pytest.raises(SystemExit, match=r"models.APP\+AT: .*stages \['at'\]"):
        main(["export", str(ckpt), "--pipeline", "--model-from", str(rp), "APP+AT", "--out", str(tmp_path / "x.ts")])
    assert not (tmp_path / "x.ts").exists()
    out = tmp_path / "gated.ts"
    main(["export", str(ckpt), "--pipeline", "--model-from", str(rp), "APP (gated)", "--out", str(out)])
    side = json.loads((tmp_path / "gated.ts.json").read_text())
    assert side["obstacle"] == {"a": 8.0, "b": 0.4, "d_max": 1.0} and side["app_max_noise_m"] == 0.3
    assert side["stages"] == ["app", "actor", "sfm_delta", "collision_monitor"]
    assert side["monitor"] == {"time_before_collision_s": 1.5}
    actor, _, _ = load_actor(ckpt)
    rows = []
    for sigma in (0.1, 0.8):  # a quiet and a noisy scan: the gate keeps APP in one and stands it down in the other
        env = make_env("empty_ed_35", batch_size=8, seed=2, num_agents=20, lidar_noise_std=sigma)
        rows.append(env.rollout(6, actor, break_when_any_done=False)[:, -1])
    td = torch.cat(rows)
    quiet = scan_noise(td["lidar"], 5.0) <= 0.3
    assert quiet.any() and not quiet.all()
    with torch.no_grad():
        eager = PedestrianPropagation(max_noise_m=0.3)(td.clone())
        eager = actor(eager)
        eager = SocialForceDelta(**sfm).inv(eager)
        hybrid = eager["action"].clone()
        eager = CollisionMonitor(time_before_collision_s=1.5).inv(eager)["action"]
        pipe = torch.jit.load(str(out))(td["lidar"], td["goal"], td["agents", "rel_pos"], td["agents", "rel_vel"],
                                        td["agents", "mask"], td["robot_vel"])
    assert torch.equal(pipe, eager)
    assert (eager[:, 0] < hybrid[:, 0]).any()  # the monitor slowed some rows
