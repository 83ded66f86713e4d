"""No host synchronisation inside a step or a training update on an accelerator (issue 16).

Without a GPU this is checked on CPU: under :func:`~trl_nav.sim.device.no_host_syncs` the kernels take
their accelerator paths, and a dispatch-level spy records every call that would make the host wait for the
device (a value read back: ``item`` / ``bool`` / ``float`` / ``int``, ``nonzero``, boolean-mask indexing,
``masked_select``, ``unique``). The same check with CUDA's own ``set_sync_debug_mode("error")`` runs in
``tests/test_cuda.py`` where a GPU exists.
"""

import collections
import traceback

import pytest
import torch
from torch.utils._python_dispatch import TorchDispatchMode

from trl_nav import make_env
from trl_nav.sim.device import no_host_syncs
from trl_nav.train.policy import load_actor
from trl_nav.transforms.strategy import with_strategy

SYNCING = {"aten._local_scalar_dense.default", "aten.nonzero.default", "aten.masked_select.default",
           "aten.unique.default", "aten._unique2.default", "aten.unique_consecutive.default",
           "aten.unique_dim.default", "aten.repeat_interleave.Tensor", "aten.repeat_interleave.self_Tensor"}


class HostSyncSpy(TorchDispatchMode):
    """Record the calls that read device values on the host, with where in ``trl_nav`` they came from."""

    def __init__(self):
        super().__init__()
        self.calls = collections.Counter()

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        name = str(func)
        masks = args[1] if name.startswith(("aten.index.Tensor", "aten.index_put")) and len(args) > 1 else []
        if name in SYNCING or any(isinstance(i, torch.Tensor) and i.dtype == torch.bool for i in masks):
            frames = [f for f in traceback.extract_stack() if "trl_nav" in f.filename and "tests" not in f.filename]
            where = f"{frames[-1].filename.rsplit('/', 2)[-1]}:{frames[-1].lineno}" if frames else "torchrl/tensordict"
            self.calls[(name, where)] += 1
        return func(*args, **(kwargs or {}))


@pytest.fixture(scope="module")
def actor():
    return load_actor("checkpoints/op_ddpg.pt")[0]


def _syncs_in_steps(env, actor, steps=6, warm=2):
    td = env.reset()
    spy = HostSyncSpy()
    with torch.no_grad():
        for i in range(warm + steps):
            td = actor(td)
            if i >= warm:
                with spy:
                    out = env.step(td)
            else:
                out = env.step(td)
            td = out["next"]
    return spy.calls


def test_the_spy_sees_a_host_read():
    spy = HostSyncSpy()
    x = torch.arange(5)
    with spy:
        int(x.max())
        x[x > 2]
    assert sum(spy.calls.values()) == 2


CASES = [("empty_ed_35", "op_ddpg", "gt"), ("empty_ed_35", "hybrid", "noisy"), ("empty_ed_35", "app_at", "gt"),
         ("empty_ed_35", "arp", "gt"), ("empty_ed_35", "app", "lidar"), ("building2_pd_20", "hybrid", "gt"),
         ("mixed", "op_ddpg", "gt")]


@pytest.mark.parametrize("scenario, preset, tracker", CASES)
def test_a_step_makes_no_host_sync_on_the_accelerator_path(actor, scenario, preset, tracker):
    params = {"sfm_delta": {"obstacle_a": 8.0, "obstacle_b": 0.4}} if preset != "op_ddpg" else {}
    env = with_strategy(make_env(scenario, batch_size=4, seed=0), preset, policy=actor, tracker=tracker, **params)
    with no_host_syncs():
        calls = _syncs_in_steps(env, actor)
    assert not calls, dict(calls)


@pytest.mark.parametrize("scenario, preset, tracker", [*CASES, ("mixed", "op_ddpg", "gt")])
def test_a_pooled_partial_reset_makes_no_host_sync_in_trl_nav(actor, scenario, preset, tracker):
    """The env's ``_reset`` and every transform's ``_reset`` read nothing back with a pool of episodes
    (``episode_pool``, the accelerator's default). TorchRL's own ``EnvBase.reset`` reads the reset mask and
    checks the done flags after it (4 reads per partial reset with torchrl 0.14), outside this code."""
    params = {"sfm_delta": {"obstacle_a": 8.0, "obstacle_b": 0.4}} if preset != "op_ddpg" else {}
    kw = {"num_agents": 20, "agent_model": "sfm", "reward": {"distg_mode": "geodesic"}} if scenario == "mixed" else {}
    env = with_strategy(make_env(scenario, batch_size=4, seed=0, episode_pool=32, **kw), preset, policy=actor,
                        tracker=tracker, **params)
    td = env.reset()
    with torch.no_grad():
        td = env.step(actor(td))["next"]
        td.set("_reset", torch.tensor([False, True, False, False])[:, None])
        td = env.reset(td)  # the first partial reset draws the pool (once per seed and goal range)
        for _ in range(3):
            td = env.step(actor(td))["next"]
        td.set("_reset", torch.tensor([True, False, True, False])[:, None])
        spy = HostSyncSpy()
        with no_host_syncs(), spy:
            out = env.reset(td)
    ours = {k: v for k, v in spy.calls.items() if k[1] != "torchrl/tensordict"}
    assert not ours, ours
    assert bool(torch.isfinite(out["lidar"]).all())


def test_a_crowd_on_a_pool_of_maps_steps_without_host_sync(actor):
    env = make_env("mixed", batch_size=4, seed=0, num_agents=40, agent_model="sfm", agent_density_range=(5.0, 15.0))
    with no_host_syncs():
        calls = _syncs_in_steps(env, actor)
    assert not calls, dict(calls)
    assert _syncs_in_steps(make_env("mixed", batch_size=4, seed=0, num_agents=40, agent_model="sfm",
                                    agent_density_range=(5.0, 15.0)), actor)  # the CPU path trims (host reads)


@pytest.mark.parametrize("scenario, preset", [("mixed", "op_ddpg"), ("empty_crossing", "arp")])
def test_the_accelerator_path_gives_the_same_rollout(actor, scenario, preset):
    """Trimmed wall lists and compacted roll-out obstacles skip only padding: both paths agree bit for bit."""
    def roll():
        env = with_strategy(make_env(scenario, batch_size=4, seed=1), preset, policy=actor)
        td, out = env.reset(), []
        with torch.no_grad():
            for _ in range(12):
                td = env.step(actor(td))["next"]
                out.append((td["lidar"].clone(), td["goal"].clone()))
        return out

    ref = roll()
    with no_host_syncs():
        fast = roll()
    for (la, ga), (lb, gb) in zip(ref, fast, strict=True):
        assert torch.equal(la, lb) and torch.equal(ga, gb)


def test_a_training_update_makes_no_host_sync(tmp_path):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from test_train import _filled_trainer

    tr = _filled_trainer(tmp_path)
    tr.update(1)
    spy = HostSyncSpy()
    with no_host_syncs(), spy:
        stats = tr.update(3)
    assert not spy.calls, dict(spy.calls)
    assert set(stats) == {"loss_actor", "loss_value"} and all(torch.isfinite(v) for v in stats.values())
