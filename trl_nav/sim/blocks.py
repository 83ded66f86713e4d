"""Running a batched kernel over cache-sized blocks of rows (the lidar and the pedestrian step use it)."""

from __future__ import annotations

import torch


def in_row_blocks(fn, rows: int, chunk: int):
    """``fn(rows_slice)`` over consecutive blocks of ``chunk`` rows, outputs (a tensor or a tuple of tensors)
    concatenated along dim 0. For batched kernels whose rows are independent: the intermediates of a
    large batch fall out of the CPU caches, a block's stay in them, and the result is bit-identical to
    one call. ``chunk <= 0`` or ``rows <= chunk`` is one call."""
    if chunk <= 0 or rows <= chunk:
        return fn(slice(None))
    outs = [fn(slice(i, i + chunk)) for i in range(0, rows, chunk)]
    if isinstance(outs[0], tuple):
        return tuple(torch.cat(parts) for parts in zip(*outs))
    return torch.cat(outs)
