"""Counter-based random streams: a draw that is a pure function of (key, counter), not of a generator's state.

A shared :class:`torch.Generator` couples every row of a batch: how many numbers one row draws decides what the
next row gets, so rows cannot be stepped apart and a row's k-th draw depends on what happened everywhere before
it. Here each stream owns a key (drawn once, at reset, from the env's generator) and its k-th uniform is
``hash(key, k)``, so

* rows and agents are independent: a subset of rows can be stepped alone and draws what it would have drawn
  in the whole batch (an evaluation skips its finished rows);
* draws are common random numbers across models in a stronger sense: an agent's k-th draw is the same whatever
  the robot did and whenever it comes.

The hash is MurmurHash3's 32-bit finaliser chained over the key's two halves and the counter, in int64
arithmetic that never overflows (products of 32-bit words split into 16-bit halves), so CPU and accelerators
agree bit for bit. Good enough for picking targets and alike; not for cryptography.
"""

from __future__ import annotations

import torch

_MASK32 = 0xFFFFFFFF
_KEY_BITS = 62


def _mul32(x: torch.Tensor, c: int) -> torch.Tensor:
    """``x * c mod 2**32`` for ``x`` in ``[0, 2**32)`` (int64), without an int64 overflow."""
    lo, hi = c & 0xFFFF, c >> 16
    return (x * lo + (((x * hi) & 0xFFFF) << 16)) & _MASK32


def _fmix32(h: torch.Tensor) -> torch.Tensor:
    """MurmurHash3's 32-bit finaliser (a bijection of ``[0, 2**32)`` with full avalanche)."""
    h = h ^ (h >> 16)
    h = _mul32(h, 0x85EBCA6B)
    h = h ^ (h >> 13)
    h = _mul32(h, 0xC2B2AE35)
    return h ^ (h >> 16)


def stream_keys(shape: tuple[int, ...], gen: torch.Generator, device: torch.device | str = "cpu") -> torch.Tensor:
    """``shape`` int64 stream keys drawn from ``gen`` (62 random bits each)."""
    return torch.randint(0, 2 ** _KEY_BITS, shape, generator=gen, device=device, dtype=torch.long)


def stream_uniform(key: torch.Tensor, counter: torch.Tensor, n: int) -> torch.Tensor:
    """Uniforms in ``[0, 1)`` ``(*key.shape, n)`` float32: draws ``counter·n … counter·n + n − 1`` of each stream.

    Args:
        key: int64 stream keys (:func:`stream_keys`).
        counter: int64 ``≥ 0``, broadcastable to ``key``: which block of ``n`` draws (e.g. an agent's k-th redraw).
        n: draws per block.

    Example:
        >>> key = torch.tensor([7, 7, 8])
        >>> u = stream_uniform(key, torch.tensor([0, 0, 0]), 4)
        >>> bool((u[0] == u[1]).all()), bool((u[0] == u[2]).all()), bool(((u >= 0) & (u < 1)).all())
        (True, False, True)
    """
    if key.dtype != torch.long or counter.dtype != torch.long:
        raise TypeError(f"stream_uniform: key and counter must be int64, got {key.dtype} and {counter.dtype}")
    key, counter = torch.broadcast_tensors(key, counter)
    index = counter[..., None] * n + torch.arange(n, device=key.device)
    lo, hi = (key & _MASK32)[..., None], ((key >> 32) & _MASK32)[..., None]
    h = _fmix32(_fmix32(_fmix32(index & _MASK32) ^ lo) ^ hi)
    h = _fmix32(h ^ ((index >> 32) & _MASK32))  # counters past 2**32 draws stay distinct
    return (h >> 8).to(torch.float32) * (1.0 / (1 << 24))
