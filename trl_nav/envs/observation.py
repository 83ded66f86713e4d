"""Observation transforms of the sensor model: lidar noise (SPEC §1.9) and observation history θ_n.

These belong with the env (they define what the policy sees in training and evaluation); the
paper's inference-time strategies live in :mod:`trl_nav.transforms`.
"""

from __future__ import annotations

import zlib
from typing import TYPE_CHECKING

import torch
from tensordict import TensorDictBase
from torchrl.envs import CatFrames, Transform
from torchrl.envs.transforms.utils import _get_reset

#: The fields of the tracked-agents observation (``agents`` in the env's observation spec, SPEC §2.3).
AGENT_FIELDS = ("rel_pos", "rel_vel", "mask")


def agent_keys(root: str = "agents") -> list[tuple[str, str]]:
    """The nested keys of the tracked-agents observation under ``root``, as transforms declare them."""
    return [(root, f) for f in AGENT_FIELDS]


def _refresh_host_values(module: Transform, incompatible_keys) -> None:
    """After ``load_state_dict``: the host copies of a transform's scalar buffers follow the loaded values
    (the copies are read per step; reading the buffers would be a device sync on an accelerator)."""
    for buffer, attr in module.host_copies.items():
        setattr(module, attr, float(getattr(module, buffer)))


def keep_host_copies(module: Transform, **copies: str) -> None:
    """Keep host (Python float) copies of scalar buffers: ``attr=buffer`` pairs, set now and after every
    ``load_state_dict``."""
    module.host_copies = {buffer: attr for attr, buffer in copies.items()}
    _refresh_host_values(module, None)
    module.register_load_state_dict_post_hook(_refresh_host_values)


def derived_seed(env_seed: int, tag: str) -> int:
    """A seed for the stream ``tag`` (e.g. a transform's class name) of an env seeded with ``env_seed``."""
    return (int(env_seed) * 1_000_003 + zlib.crc32(tag.encode())) % (2**63 - 1)


def derived_generator(env_rng: torch.Generator, tag: str) -> torch.Generator:
    """A generator of its own for one stochastic transform, seeded from the env's seed and ``tag``.

    Common random numbers: a transform that draws from the env's generator shifts every later draw of
    the env (lidar noise, pedestrian targets, resets), so models with and without it would not see the
    same episodes. Its own stream, fixed by the env seed, keeps the env's draws the same under every
    strategy and still makes the transform's draws reproducible.
    """
    return torch.Generator(device=env_rng.device).manual_seed(derived_seed(env_rng.initial_seed(), tag))


def env_generator(transform: Transform, fallback: torch.Generator, device) -> torch.Generator:
    """The generator ``transform`` draws from: a bound ``transform.env_rng`` when its device fits, else a
    stream of its own derived (once) from the seed of the NavEnv it is attached to
    (:func:`derived_generator`), else ``fallback`` (outside an env).

    Binding: :func:`~trl_nav.envs.scenarios.make_env` binds the lidar noise to the env's generator (the
    noise is part of the sensor, drawn the same way under every strategy); strategies bind their
    transforms to derived streams (:func:`~trl_nav.transforms.strategy.with_strategy`).
    """
    bound = getattr(transform, "env_rng", None)
    if bound is not None and bound.device == torch.device(device):
        return bound
    if getattr(transform, "_container", None) is None:
        return fallback
    parent = transform.parent
    base = getattr(parent, "base_env", None) if parent is not None else None
    rng = getattr(base, "rng", None)
    if rng is not None and rng.device == torch.device(device):
        transform.env_rng = derived_generator(rng, type(transform).__name__)
        return transform.env_rng
    return fallback


def reset_rows(transform: Transform, tensordict: TensorDictBase | None, batch: int, device) -> torch.Tensor:
    """``(batch,)`` bool: the rows a reset call resets, read the way TorchRL's own transforms read it
    (``_get_reset`` on the parent env's reset key; every row when there is no ``_reset`` entry, e.g. a full
    reset or a transform used outside an env)."""
    if tensordict is None:
        return torch.ones(batch, dtype=torch.bool, device=device)
    parent = transform.parent
    key = parent.reset_keys[0] if parent is not None and parent.reset_keys else "_reset"
    return _get_reset(key, tensordict).reshape(batch).to(device)


class _SensorTransform(Transform):
    """A sensor-model transform drawing from the env's generator (bound by ``make_env``), else from a
    fallback generator of its own (``self._gen``, moved to the data's device on first use)."""

    _gen: torch.Generator

    def _generator(self, device: torch.device) -> torch.Generator:
        if self._gen.device != device:
            self._gen = torch.Generator(device=device).manual_seed(int(self._gen.initial_seed()))
        return env_generator(self, self._gen, device)


class LidarNoise(_SensorTransform):
    """Additive Gaussian lidar noise N(0, σ) per beam, then clipped to ``[0, range_max]`` (SPEC §1.9).

    Draws from the base env's generator when attached to a :class:`NavEnv` (so the env seed fixes
    the noise), else from its own generator seeded with ``seed``. The noise-free scan stays in
    the env (r_clear, collisions); with ``keep_clean_key`` it is also kept under that key.

    Args:
        std_m: σ [m]; 0 disables the noise.
        range_max: clip bound [m].
        in_keys: the lidar key(s).
        keep_clean_key: optional key receiving a copy of the noise-free ranges.
        seed: seed of the fallback generator.
    """

    if TYPE_CHECKING:  # buffers (register_buffer), for the type checker; TorchScript must not see them
        std_m: torch.Tensor

    def __init__(self, std_m: float, range_max: float = 5.0, in_keys=("lidar",), keep_clean_key: str | None = None,
                 seed: int = 0) -> None:
        if std_m < 0:
            raise ValueError(f"lidar_noise_std must be >= 0 [m], got {std_m}")
        in_keys = list(in_keys)
        out_keys = list(in_keys) + ([keep_clean_key] if keep_clean_key is not None else [])
        super().__init__(in_keys=in_keys, out_keys=out_keys)
        self.register_buffer("std_m", torch.tensor(float(std_m)))
        self.std_host: float = 0.0  # the buffer's value on the host: read per step without a device sync
        keep_host_copies(self, std_host="std_m")
        self.range_max = float(range_max)
        self.keep_clean_key = keep_clean_key
        self._gen = torch.Generator().manual_seed(seed)

    def _call(self, td: TensorDictBase) -> TensorDictBase:
        for key in self.in_keys:
            clean = td.get(key)
            if self.keep_clean_key is not None:
                td.set(self.keep_clean_key, clean.clone())
            if self.std_host > 0:
                noise = torch.randn(clean.shape, generator=self._generator(clean.device), device=clean.device)
                td.set(key, (clean + self.std_m * noise).clamp(0.0, self.range_max))
        return td

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Apply to a standalone TensorDict (outside an env)."""
        return self._call(tensordict)

    def transform_observation_spec(self, observation_spec):
        """Declare the keys this transform writes (TorchRL's spec hook)."""
        if self.keep_clean_key is not None:
            observation_spec[self.keep_clean_key] = observation_spec[self.in_keys[0]].clone()
        return observation_spec


class LidarArtifacts(_SensorTransform):
    """Domain randomisation of the lidar beyond Gaussian noise: what real scanners get wrong.

    Per beam and step, with probability ``max_range_p`` a beam reads ``range_max`` (no return: glass,
    black or grazing surfaces), with ``short_p`` a spurious short return uniform in [0, true range] (dust,
    rain, a person's leg passing); per episode (drawn at reset, per robot) an extra Gaussian noise σ
    uniform in ``extra_std_range`` [m]. Applied after :class:`LidarNoise`, clipped to ``[0, range_max]``.
    Draws from the env's generator like the lidar noise (part of the sensor model, the same under every
    strategy). Training-time only (:func:`~trl_nav.envs.scenarios.make_env` options ``lidar_max_range_p``,
    ``lidar_short_p``, ``lidar_extra_std_range``).

    Args:
        max_range_p: per-beam probability of a max-range reading.
        short_p: per-beam probability of a spurious short return.
        extra_std_range: ``(low, high)`` [m] of the per-episode extra noise σ.
        range_max: clip bound [m].
        seed: seed of the fallback generator (outside an env).
    """

    def __init__(self, max_range_p: float = 0.0, short_p: float = 0.0,
                 extra_std_range: tuple[float, float] = (0.0, 0.0), range_max: float = 5.0,
                 in_keys=("lidar",), seed: int = 0) -> None:
        lo, hi = (float(v) for v in extra_std_range)
        for name, p in (("lidar_max_range_p", max_range_p), ("lidar_short_p", short_p)):
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"{name} must be a probability in [0, 1], got {p}")
        if not 0.0 <= lo <= hi:
            raise ValueError(f"lidar_extra_std_range must be (low, high) with 0 <= low <= high [m], got "
                             f"{extra_std_range}")
        super().__init__(in_keys=list(in_keys), out_keys=list(in_keys))
        self.max_range_p, self.short_p, self.extra_std_range = float(max_range_p), float(short_p), (lo, hi)
        self.range_max = float(range_max)
        self._gen = torch.Generator().manual_seed(seed)
        self.episode_std: torch.Tensor | None = None  # (B,) this episode's extra σ per robot

    def _draw_std(self, batch: int, device, rows: torch.Tensor | None) -> None:
        lo, hi = self.extra_std_range
        if hi <= 0:
            return
        if self.episode_std is None or self.episode_std.numel() != batch or self.episode_std.device != device:
            self.episode_std = torch.full((batch,), lo, device=device)
            rows = None
        n = batch if rows is None else int(rows.numel())
        std = lo + (hi - lo) * torch.rand(n, generator=self._generator(device), device=device)
        if rows is None:
            self.episode_std = std
        else:
            self.episode_std = self.episode_std.index_put((rows,), std)

    def _call(self, td: TensorDictBase) -> TensorDictBase:
        for key in self.in_keys:
            r = td.get(key)
            gen = self._generator(r.device)
            if self.extra_std_range[1] > 0:
                if self.episode_std is None:
                    self._draw_std(r.shape[0], r.device, None)
                assert self.episode_std is not None  # drawn just above
                std = self.episode_std.reshape(-1, *([1] * (r.dim() - 1)))
                r = r + std * torch.randn(r.shape, generator=gen, device=r.device)
            if self.short_p > 0:
                u = torch.rand(r.shape, generator=gen, device=r.device)
                r = torch.where(u < self.short_p, r * torch.rand(r.shape, generator=gen, device=r.device), r)
            if self.max_range_p > 0:
                u = torch.rand(r.shape, generator=gen, device=r.device)
                r = torch.where(u < self.max_range_p, torch.full_like(r, self.range_max), r)
            td.set(key, r.clamp(0.0, self.range_max))
        return td

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        r = tensordict_reset.get(self.in_keys[0])
        rows = reset_rows(self, tensordict, r.shape[0], r.device).nonzero().squeeze(-1)
        self._draw_std(r.shape[0], r.device, rows)
        return self._call(tensordict_reset)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Apply to a standalone TensorDict (outside an env)."""
        return self._call(tensordict)


def observation_history(frames: int, keys=("lidar", "goal")) -> CatFrames:
    """θ_n history over ``keys`` (newest last along the last dim); partial resets refill per row."""
    if frames < 1:
        raise ValueError(f"history (θ_n) must be >= 1, got {frames}")
    return CatFrames(N=frames, dim=-1, in_keys=list(keys), out_keys=list(keys))
