"""Ray tasks for the harness and the sweeps: one cluster session, results handed back as tasks finish.

Ray is imported only when used (``trl-nav eval --ray``, ``trl-nav sweep --ray``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from typing import Any


@contextmanager
def ray_session(workers: int = 1, address: str | None = None) -> Iterator[Any]:
    """The ``ray`` module on a running cluster: the one already initialised in this process, the cluster at
    ``address`` (e.g. ``auto``, ``ray://head:10001``), or a local one of ``workers`` CPUs started (and shut
    down) here."""
    import ray

    started = not ray.is_initialized()
    if started:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=max(1, workers), include_dashboard=False, log_to_driver=False)
    try:
        yield ray
    finally:
        if started:
            ray.shutdown()


def run_tasks(fn: Callable, calls: Iterable[tuple[Any, tuple]], workers: int = 1, address: str | None = None,
              retries: int = 3) -> Iterator[tuple[Any, Any]]:
    """``(key, fn(*args))`` for every ``(key, args)`` of ``calls``, each a Ray task of one CPU, in the order
    they finish; a task whose worker dies is run again (up to ``retries`` times)."""
    with ray_session(workers, address) as ray:
        task = ray.remote(num_cpus=1, max_retries=retries)(fn)
        pending = {task.remote(*args): key for key, args in calls}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                yield pending.pop(ref), ray.get(ref)
