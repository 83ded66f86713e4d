"""Running a batched kernel over cache-sized blocks of rows (the lidar and the pedestrian step use it)."""

from __future__ import annotations

import math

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


def block_rows(rows: int, chunk: int, budget: int, per_row: int, multiple: int = 32) -> int:
    """Rows per block for :func:`in_row_blocks` over ``rows`` rows: at most ``chunk`` (0: one call), and with a
    ``budget`` (0: none) at most that many elements of ``per_row`` each, in whole multiples of ``multiple`` rows and
    at least ``multiple`` (a block then spans whole vector widths), spread evenly (100 rows in blocks of up to 96:
    64 + 36, not 96 + 4). ``sfm_block_pairs``: the pair terms of a large crowd stay in the caches."""
    if chunk <= 0 or budget <= 0:
        return chunk
    fit = min(chunk, max(multiple, budget // max(per_row, 1) // multiple * multiple))
    if rows <= fit:
        return fit
    per_block = math.ceil(rows / math.ceil(rows / fit))
    return min(fit, math.ceil(per_block / multiple) * multiple)
