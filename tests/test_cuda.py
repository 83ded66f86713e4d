"""CUDA end to end (issue 16): runs where a GPU exists; elsewhere every case is reported as skipped.

- no host synchronisation inside a step (every strategy preset), a partial reset (from the env's pool of
  episodes) or a training update, checked by CUDA itself (``torch.cuda.set_sync_debug_mode("error")``);
- a CPU and a CUDA env stepped from the same state with the same actions agree within float tolerance;
- a short training run and an evaluation cell on ``device: cuda``.

The CPU-side check of the same sync-free paths runs everywhere (``tests/test_host_syncs.py``).
"""

from contextlib import contextmanager

import pytest
import torch

from trl_nav import make_env
from trl_nav.train.policy import load_actor
from trl_nav.transforms.strategy import with_strategy

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device on this machine")

OBSTACLES = {"sfm_delta": {"obstacle_a": 8.0, "obstacle_b": 0.4}}


@contextmanager
def sync_errors():
    torch.cuda.synchronize()
    torch.cuda.set_sync_debug_mode("error")
    try:
        yield
    finally:
        torch.cuda.set_sync_debug_mode("default")


@pytest.fixture(scope="module")
def actor():
    return load_actor("checkpoints/op_ddpg.pt")[0].to("cuda")


@pytest.mark.parametrize("scenario, preset, tracker", [
    ("empty_ed_35", "op_ddpg", "gt"), ("empty_ed_35", "hybrid", "noisy"), ("empty_ed_35", "app_at", "gt"),
    ("empty_ed_35", "arp", "gt"), ("empty_ed_35", "app", "lidar"), ("building2_pd_20", "hybrid", "gt"),
    ("mixed", "op_ddpg", "gt")])
def test_a_cuda_step_makes_no_host_sync(actor, scenario, preset, tracker):
    params = OBSTACLES if preset != "op_ddpg" else {}
    env = with_strategy(make_env(scenario, batch_size=64, seed=0, device="cuda"), preset, policy=actor,
                        tracker=tracker, **params)
    td = env.reset()
    with torch.no_grad():
        for _ in range(2):
            td = env.step(actor(td))["next"]
        with sync_errors():
            for _ in range(5):
                td = env.step(actor(td))["next"]
    assert td["lidar"].device.type == "cuda" and bool(torch.isfinite(td["lidar"]).all())


@pytest.mark.parametrize("scenario, kw", [("empty_ed_35", {}), ("building2_pd_20", {"episode_pool": 64}),
                                          ("mixed", {"num_agents": 20, "agent_model": "sfm",
                                                     "reward": {"distg_mode": "geodesic"}})])
def test_a_cuda_partial_reset_makes_no_host_sync(scenario, kw):
    """The env's partial reset from its pool of episodes (the accelerator's default; TorchRL's ``reset`` wrapper
    around it reads the mask, checked apart in tests/test_host_syncs.py)."""
    from tensordict import TensorDict

    env = make_env(scenario, batch_size=64, seed=0, device="cuda", **kw).base_env
    env.reset()
    mask = torch.arange(64, device="cuda") % 3 == 0
    td = TensorDict({"_reset": mask[:, None]}, batch_size=[64], device="cuda")
    env._reset(td)  # the first partial reset draws the pool
    with sync_errors():
        out = env._reset(td)
    assert bool((env.steps[mask] == 0).all()) and bool(torch.isfinite(out["lidar"]).all())
    env.check_resets()


def test_a_cuda_training_update_makes_no_host_sync(tmp_path):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from test_train import _tiny

    from trl_nav.train.ddpg import BUFFER_KEYS, Trainer

    tr = Trainer(_tiny(tmp_path, device="cuda"))
    with torch.no_grad():
        td = tr.env.rollout(40, tr.explore, break_when_any_done=False)
    tr.buffer.extend(td.reshape(-1).select(*BUFFER_KEYS))
    tr.update(2)
    with sync_errors():
        stats = tr.update(3)
    assert all(v.device.type == "cuda" for v in stats.values())


def _copy_state(src, dst):
    for name in ("pose", "goal_pos", "vel", "commanded", "steps", "goal_dist", "ranges", "v_cap"):
        getattr(dst, name).copy_(getattr(src, name).to(getattr(dst, name).device))


@pytest.mark.parametrize("scenario", ["train", "building2"])
def test_cpu_and_cuda_agree_from_the_same_state(scenario):
    """The generators of the two devices draw other episodes; from the same state, with the same actions and
    no noise, the kernels give the same trajectories and scans within float tolerance."""
    opts = {"lidar_noise_std": 0.0}
    cpu = make_env(scenario, batch_size=32, seed=0, **opts)
    gpu = make_env(scenario, batch_size=32, seed=0, device="cuda", **opts)
    cpu.reset()
    gpu.reset()
    _copy_state(cpu.base_env, gpu.base_env)
    g = torch.Generator().manual_seed(0)
    for _ in range(15):
        a = torch.stack((torch.rand(32, generator=g) * 0.8, torch.rand(32, generator=g) * 2 - 1), -1)
        oc = cpu.step(_obs(cpu, a))["next"]
        og = gpu.step(_obs(gpu, a.cuda()))["next"]
        torch.testing.assert_close(og["lidar"].cpu(), oc["lidar"], atol=1e-4, rtol=0)
        torch.testing.assert_close(og["goal"].cpu(), oc["goal"], atol=1e-4, rtol=1e-5)
        torch.testing.assert_close(gpu.base_env.pose.cpu(), cpu.base_env.pose, atol=1e-5, rtol=0)


def test_the_compiled_step_on_cuda_makes_no_host_sync_and_is_the_eager_step():
    """``compile_step`` on CUDA: the whole step as one graph, no host synchronisation inside it, and the eager CUDA
    step's trajectories from the same state within float tolerance."""
    from trl_nav.envs.config import NavEnvConfig
    from trl_nav.envs.nav_env import NavEnv

    envs = [NavEnv(NavEnvConfig(map="building2", num_agents=20, agent_model="sfm", compile_step=c), batch_size=64,
                   device="cuda", seed=0) for c in (False, True)]
    for env in envs:
        env.reset()
    _copy_state(envs[0], envs[1])
    for name in envs[0].crowd.STATE:
        setattr(envs[1].crowd, name, getattr(envs[0].crowd, name).clone())
    g = torch.Generator().manual_seed(0)
    for i in range(10):
        a = torch.stack((torch.rand(64, generator=g) * 0.8, torch.rand(64, generator=g) * 2 - 1), -1).cuda()
        eager = envs[0]._step(_obs(envs[0], a))
        if i < 2:
            fused = envs[1]._step(_obs(envs[1], a))  # compiles
        else:
            with sync_errors():
                fused = envs[1]._step(_obs(envs[1], a))
        torch.testing.assert_close(fused["lidar"], eager["lidar"], atol=1e-3, rtol=0)
        torch.testing.assert_close(envs[1].pose, envs[0].pose, atol=1e-4, rtol=0)


def _obs(env, action):
    from tensordict import TensorDict

    return TensorDict({"action": action}, batch_size=env.batch_size, device=env.device)


def test_training_and_an_eval_cell_run_on_cuda(tmp_path):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from conftest import write_tiny_eval_recipe
    from test_train import _tiny

    from trl_nav.eval.harness import Harness, load_recipe
    from trl_nav.train.ddpg import Trainer

    tr = Trainer(_tiny(tmp_path, device="cuda", collector={"total_frames": 512}))
    tr.train()
    assert tr.frames == 512 and next(tr.actor.parameters()).device.type == "cuda"
    path, _ = write_tiny_eval_recipe(tmp_path)
    res = Harness(load_recipe(path, ["device=cuda"]), tmp_path / "eval").run()
    assert res["cells"] and all(c["spec"]["device"] == "cuda" for c in res["cells"].values()
                                if "dwa" not in c["model"].lower())


def test_the_cuda_graph_learner_matches_eager_and_checkpoints_load():
    """``optim.cudagraphs``: the whole update captured in one CUDA graph after its eager warm-up calls, then
    replayed; from the same batches the same losses and weights as the eager CUDA learner (float tolerance), and a
    checkpoint the eager learner loads."""
    import sys
    import tempfile
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from test_train import _tiny

    from trl_nav.train.ddpg import BUFFER_KEYS, CUDAGRAPH_WARMUP, Trainer

    runs = {}
    for graphed in (False, True):
        torch.manual_seed(0)
        tmp = Path(tempfile.mkdtemp())
        tr = Trainer(_tiny(tmp, device="cuda", optim={"updates_per_batch": 4, "cudagraphs": graphed}))
        with torch.no_grad():
            td = tr.env.rollout(40, tr.explore, break_when_any_done=False)
        tr.buffer.extend(td.reshape(-1).select(*BUFFER_KEYS))
        torch.manual_seed(1)  # the same sampled batches for both
        stats = tr.update(CUDAGRAPH_WARMUP + 6)  # warm-up, capture and replays
        torch.cuda.synchronize()
        runs[graphed] = (stats, {k: v.detach().clone() for k, v in tr.loss.state_dict().items()}, tr)
    (s0, w0, eager), (s1, w1, graph) = runs[False], runs[True]
    for k in ("loss_value", "loss_actor"):
        assert float(s0[k]) == pytest.approx(float(s1[k]), rel=1e-3, abs=1e-5)
    assert w0.keys() == w1.keys() and all(torch.allclose(w0[k], w1[k], atol=1e-4) for k in w0)
    assert graph.updates == eager.updates == CUDAGRAPH_WARMUP + 6
    eager.load_state_dict(graph.state_dict())
