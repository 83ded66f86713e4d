"""One contract every transform of the package keeps, checked the way TorchRL tests its own transforms:
alone on a TensorDict, in a ``Compose`` of a ``TransformedEnv`` (specs), inside the envs of a ``SerialEnv``,
rows left alone on a partial reset, the same roll-out for the same seed, and a state-dict round trip after
stepping."""

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import Compose, SerialEnv, TransformedEnv
from torchrl.envs.utils import check_env_specs

from trl_nav import make_env
from trl_nav.envs.observation import LidarArtifacts, LidarNoise
from trl_nav.models.networks import make_actor
from trl_nav.transforms import (
    AnticipativeTurn,
    CollisionMonitor,
    PedestrianPropagation,
    RobotPedestrianPropagation,
    SocialForceDelta,
)
from trl_nav.transforms.global_path import GlobalPathGoal
from trl_nav.transforms.strategy import make_tracker
from trl_nav.transforms.trackers import NoisyTracker

B = 3


def _env(seed: int = 3):
    return make_env("empty_ed_35", batch_size=B, seed=seed)


def _arp(env):
    torch.manual_seed(0)
    return RobotPedestrianPropagation(make_actor(), horizon=4)


# name -> (factory(env), kind): "obs" transforms act on what the env returns (forward / _call), "action"
# transforms on the action the policy wrote (Transform.inv).
TRANSFORMS = {
    "LidarNoise": (lambda env: LidarNoise(0.2, keep_clean_key="lidar_clean"), "obs"),
    "LidarArtifacts": (lambda env: LidarArtifacts(max_range_p=0.05, short_p=0.05, extra_std_range=(0.0, 0.2)), "obs"),
    "NoisyTracker": (lambda env: NoisyTracker(), "obs"),
    "LidarTracker": (lambda env: make_tracker("lidar", env), "obs"),
    "APP": (lambda env: PedestrianPropagation(), "obs"),
    "SocialForceDelta": (lambda env: SocialForceDelta(obstacle_a=8.0, obstacle_b=0.4), "action"),
    "AT": (lambda env: AnticipativeTurn(), "action"),
    "ARP": (_arp, "action"),
    "CollisionMonitor": (lambda env: CollisionMonitor(), "action"),
    "GlobalPath": (lambda env: GlobalPathGoal(env=env), "obs"),
}


def _wrapped(name, seed=3):
    factory, _ = TRANSFORMS[name]
    base = _env(seed)
    t = factory(base)
    return TransformedEnv(base, Compose(t)), t


def _actions(n, seed=0):
    g = torch.Generator().manual_seed(seed)
    return [torch.stack((torch.rand(B, generator=g) * 1.2 - 0.2, torch.rand(B, generator=g) * 2 - 1), -1)
            for _ in range(n)]


def _roll(env, actions):
    td = env.reset()
    out = []
    for a in actions:
        td = env.step(td.set("action", a.clone()))
        out.append(td["next"].clone())
        td = td["next"]
    return out


def _row_tensors(t):
    """The transform's per-row tensors (buffers and tensor attributes with a leading batch dimension)."""
    state = {k: v for k, v in t.state_dict(keep_vars=True).items() if v.dim() and v.shape[0] == B}
    for k, v in vars(t).items():
        if isinstance(v, torch.Tensor) and v.dim() and v.shape[0] == B:
            state[k] = v
    return state


def _row_state(t):
    return {k: v.clone() for k, v in _row_tensors(t).items()}


@pytest.mark.parametrize("name", list(TRANSFORMS))
class TestTransformContract:
    def test_alone_on_a_tensordict(self, name):
        factory, kind = TRANSFORMS[name]
        env = _env()
        t = factory(env)
        td = env.reset()
        td.set("action", _actions(1)[0])
        before = td.clone()
        out = t.inv(td.clone()) if kind == "action" else t(td.clone())
        if kind == "action":
            assert out["action"].shape == (B, 2) and bool(torch.isfinite(out["action"]).all())
        else:  # the declared outputs are written, and the inputs of other keys are left alone
            for key in t.out_keys:
                assert key in out.keys(True, True)
        assert torch.equal(out["goal"], before["goal"])

    def test_specs_in_a_compose(self, name):
        env, _ = _wrapped(name)
        check_env_specs(env, seed=0)

    def test_inside_the_envs_of_a_serial_env(self, name):
        factory, _ = TRANSFORMS[name]

        def make():
            base = _env()
            return TransformedEnv(base, Compose(factory(base)))

        env = SerialEnv(2, make)
        try:
            td = env.rollout(5, break_when_any_done=False)
            assert td.batch_size == (2, B, 5)
            assert bool(torch.isfinite(td["next", "lidar"]).all())
        finally:
            env.close()

    def test_a_partial_reset_leaves_the_other_rows_alone(self, name):
        env, t = _wrapped(name)
        _roll(env, _actions(6))
        # mid-episode state that differs per row (a turn in progress, live tracks, drawn noise levels)
        for v in _row_tensors(t).values():
            with torch.no_grad():
                v.copy_((torch.arange(v.numel()).reshape(v.shape) % 7 + 1).to(v.dtype))
        before = _row_state(t)
        mask = torch.zeros(B, 1, dtype=torch.bool)
        mask[0] = True
        env.reset(TensorDict({"_reset": mask}, batch_size=[B]))
        after = _row_state(t)
        assert set(before) == set(after)
        for k in before:
            assert torch.equal(before[k][1:], after[k][1:]), k
        if name in ("AT", "LidarTracker", "LidarArtifacts"):  # they hold per-row state
            assert before and any(not torch.equal(before[k][0], after[k][0]) for k in before)

    def test_same_seed_same_rollout(self, name):
        outs = [_roll(_wrapped(name)[0], _actions(8)) for _ in range(2)]
        for a, b in zip(*outs, strict=True):
            for key in ("lidar", "goal", "reward", "done"):
                assert torch.equal(a[key], b[key]), key
        other = _roll(_wrapped(name, seed=4)[0], _actions(8))
        assert not all(torch.equal(a["lidar"], b["lidar"]) for a, b in zip(outs[0], other, strict=True))

    def test_state_dict_round_trip_after_stepping(self, name):
        env, t = _wrapped(name)
        _roll(env, _actions(5))
        sd = t.state_dict()
        t2 = TRANSFORMS[name][0](env.base_env)
        t2.load_state_dict(sd)
        sd2 = t2.state_dict()
        assert set(sd) == set(sd2)
        for k in sd:
            assert torch.equal(sd[k], sd2[k]), k

    def test_reads_only_the_keys_it_declares(self, name):
        """Given only its declared ``in_keys`` (and ``in_keys_inv``), a transform computes what it computes on
        the full TensorDict: every key it reads is declared."""
        factory, kind = TRANSFORMS[name]
        env = _env()
        td = env.reset()
        for a in _actions(4):  # mid-episode: agents in view, velocities non-zero
            td = env.step(td.set("action", a))["next"]
        td.set("action", _actions(1, seed=5)[0])
        declared = [*factory(env).in_keys, *(factory(env).in_keys_inv if kind == "action" else [])]
        assert declared, "a transform declares what it reads"
        full, only = factory(env), factory(env)
        if kind == "action":
            a, b = full.inv(td.clone()), only.inv(td.select(*declared, strict=False))
            assert torch.equal(a["action"], b["action"])
        else:
            a, b = full(td.clone()), only(td.select(*declared, strict=False))
            for key in full.out_keys:
                assert torch.equal(a[key], b[key]), key
