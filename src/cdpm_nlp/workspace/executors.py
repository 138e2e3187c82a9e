"""Where a sweep's tasks run, for every kind of robot (``grid_sweep``, ``pose_sweep``): local worker
processes (``pool.pmap``) or a Dask cluster (``distributed``: a scheduler address or a Client). The
results come back in task order whatever the executor, so a sweep whose tasks depend on the grid
alone (not on the workers) gives the same numbers, bit for bit, with any jobs and either executor.
"""
from __future__ import annotations

import os
import sys
import time
from typing import Any, Callable, Sequence

from cdpm_nlp.errors import UsageError
from cdpm_nlp.workspace.pool import pmap

EXECUTORS = ("local", "dask")


def check(executor: str, jobs: int | None) -> int:
    """Validate the executor's name; the number of local worker processes (default: all cores)."""
    if executor not in EXECUTORS:
        raise UsageError(f"executor: must be 'local' or 'dask', got {executor!r}")
    jobs = (os.cpu_count() or 1) if jobs is None else int(jobs)
    if jobs < 1:
        raise UsageError(f"jobs: must be >= 1, got {jobs}")
    return jobs


class Progress:
    """A progress bar on stderr (a terminal only) over ``total`` points; ``once()`` runs at the first
    update (work for this process while the workers solve)."""

    def __init__(self, total: int, enabled: bool, once: Callable[[], None] | None = None) -> None:
        self.total, self.done, self.t0 = total, 0, time.perf_counter()
        self.enabled = enabled and sys.stderr.isatty()
        self._last = 0.0
        self._once = once

    def update(self, k: int) -> None:
        if self._once is not None:
            once, self._once = self._once, None
            once()
        self.done += k
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self._last < 0.1 and self.done < self.total:
            return
        self._last = now
        el = now - self.t0
        rate = self.done / el if el > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("inf")
        w = 30
        fill = int(w * self.done / self.total) if self.total else w
        sys.stderr.write(f"\r[{'#' * fill}{'.' * (w - fill)}] {self.done}/{self.total} points "
                         f"{rate:6.0f} pts/s ETA {eta:5.1f} s")
        if self.done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def map_tasks(fn: Callable[[Any], Any], tasks: Sequence[Any], jobs: int, executor: str, scheduler=None,
              progress: Progress | None = None, weight: Callable[[Any], int] = len) -> list:
    """``[fn(t) for t in tasks]`` in task order: on ``jobs`` local processes, or on the Dask cluster
    of ``scheduler`` (an address, connected to and closed here, or a ``distributed.Client``) with
    ``executor='dask'``; ``progress`` advances by ``weight(result)`` as each result arrives."""
    bar = progress if progress is not None else Progress(len(tasks), False)
    if executor == "dask":
        return _dask_map(fn, tasks, scheduler, lambda r: bar.update(weight(r)))
    return pmap(fn, tasks, jobs, on_result=lambda r: bar.update(weight(r)))


def _dask_map(fn, tasks, scheduler, on_result) -> list:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise UsageError("--executor dask needs the optional extra: pip install 'cdpm_nlp[dask]'") from None
    if scheduler is None:
        raise UsageError("--executor dask needs --scheduler ADDRESS")
    try:
        client = Client(scheduler, timeout="20s") if isinstance(scheduler, str) else scheduler
    except (OSError, TimeoutError, ValueError) as exc:  # ValueError: a malformed address
        raise UsageError(f"--scheduler: cannot connect to {scheduler!r}: {exc}") from None
    try:
        futures = client.map(fn, tasks, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        out = [None] * len(tasks)
        for fut in as_completed(futures):
            out[index[fut.key]] = fut.result()
            on_result(out[index[fut.key]])
        return out
    finally:
        if isinstance(scheduler, str):
            client.close()
