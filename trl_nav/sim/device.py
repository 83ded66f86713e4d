"""Where a kernel may read a tensor's values on the host to shrink its own work.

On CPU, reading a value (``int(t.max())``, ``t.nonzero()``, ``if t.any()``) is free, and the kernels use it to
skip padding (trimmed wall lists, compacted roll-out obstacles) or to draw only what changed (targets of the
pedestrians that arrived). On an accelerator each such read is a host synchronisation that stalls the stream,
so there the kernels take their dense paths instead: the same results for the trims (the padding they skip
is never hit), a dense draw merged with ``torch.where`` for the redraws. :func:`no_host_syncs` forces the
dense paths on CPU too (tests check that a step then makes no host-syncing call).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch

_forced = 0


def cpu_subsets_ok(t: torch.Tensor) -> bool:
    """Whether ``t`` is on CPU outside :func:`no_host_syncs`: a compiled step may then call an opaque operator that
    reads it on the host (e.g. ``trl_nav::redraw_arrived``), where a read in the traced code would break the graph."""
    return t.device.type == "cpu" and not _forced


def host_reads_ok(t: torch.Tensor) -> bool:
    """Whether a kernel may read values of ``t`` on the host (CPU tensors, outside :func:`no_host_syncs` and outside
    a ``torch.compile`` trace: a host read there would break the graph, so a compiled step takes the dense paths)."""
    return cpu_subsets_ok(t) and not torch.compiler.is_compiling()


def live_rows(live: torch.Tensor | None) -> torch.Tensor | None:
    """The 1-D index of the True rows of ``live`` ``(B,)`` (or ``(B, 1)``) when they are a proper subset and the
    host may read them (a kernel then works on those rows only); None means every row (no mask, all True, or an
    accelerator)."""
    if live is None or not host_reads_ok(live) or bool(live.all()):
        return None
    return live.reshape(-1).nonzero().squeeze(-1)


@contextmanager
def no_host_syncs() -> Iterator[None]:
    """Take the accelerator's sync-free paths on every device inside the block."""
    global _forced
    _forced += 1
    try:
        yield
    finally:
        _forced -= 1
