"""A process-parallel map that always stops cleanly.

The workers ignore SIGINT (a Ctrl-C in a terminal reaches the whole process group); the parent
alone handles it: it kills and joins its workers before a KeyboardInterrupt goes on, and an
interrupted CLI process (``shutdown``) kills every live worker (``kill_workers``) before it exits.
A failing task stops the map with the task's own exception; a worker that dies stops it with a
``WorkerError``; a worker whose parent dies, even by SIGKILL, is killed with it (Linux) or exits
by itself within half a second. There is no manager thread in the parent (``concurrent.futures``
can hang in its shutdown when workers die mid-queue).
"""
from __future__ import annotations

import multiprocessing as mp
import multiprocessing.connection as mpc
import os
import pickle
import signal
import sys
import threading
import time
import traceback
from typing import Any, Callable, Sequence

from cdpm_nlp.errors import CdpmError

_LIVE: dict[int, Any] = {}  # pid -> the worker process, while a map runs


class WorkerError(CdpmError, RuntimeError):
    """A worker process died, or its task failed with an exception that cannot be sent back."""


def pmap(fn: Callable[[Any], Any], tasks: Sequence[Any], jobs: int,
         on_result: Callable[[Any], None] | None = None) -> list:
    """``[fn(t) for t in tasks]`` on ``jobs`` processes, in task order; ``on_result`` sees each
    result as it arrives (in completion order)."""
    tasks = list(tasks)
    if jobs <= 1 or len(tasks) <= 1:
        out = []
        for t in tasks:
            out.append(fn(t))
            if on_result is not None:
                on_result(out[-1])
        return out
    ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
    counter = ctx.Value("l", 0)  # index of the next task to take
    procs, conns = [], []
    try:
        for _ in range(min(jobs, len(tasks))):
            r, w = ctx.Pipe(duplex=False)
            p = ctx.Process(target=_work, args=(fn, tasks, counter, w, os.getpid()), daemon=True)
            p.start()
            _LIVE[p.pid] = p
            w.close()
            procs.append(p)
            conns.append(r)
        return _collect(conns, len(tasks), on_result)
    finally:
        for p in procs:
            if p.is_alive():
                p.kill()
        for p in procs:
            p.join()
            _LIVE.pop(p.pid, None)
        for c in conns:
            c.close()


def kill_workers() -> None:
    """Kill every worker of a running map and wait for it (an interrupted process, about to exit)."""
    for pid in list(_LIVE):
        try:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
        except OSError:  # already gone, or reaped by its map
            pass
        _LIVE.pop(pid, None)


def _collect(conns, total: int, on_result) -> list:
    out: list = [None] * total
    done, live = 0, list(conns)
    while done < total:
        if not live:
            raise WorkerError(f"a worker process died; {total - done} of {total} tasks were not done")
        for c in mpc.wait(live):
            try:
                kind, i, payload = c.recv()
            except (EOFError, OSError):
                live.remove(c)
                continue
            if kind == "error":
                raise _revive(payload)
            out[i] = payload
            done += 1
            if on_result is not None:
                on_result(payload)
    return out


def _work(fn, tasks, counter, conn, parent: int) -> None:
    """Worker loop: take the next index, send back ``(kind, index, payload)``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent()
    _watch_parent(parent)
    try:
        while True:
            with counter.get_lock():
                i = counter.value
                if i >= len(tasks):
                    return
                counter.value = i + 1
            try:
                res = fn(tasks[i])
            except BaseException as exc:  # sent to the parent, which re-raises it
                conn.send(("error", i, _portable(exc)))
                return
            conn.send(("ok", i, res))
    finally:
        conn.close()


def _portable(exc: BaseException):
    """The exception if it pickles, else its text (with the worker's traceback)."""
    try:
        pickle.dumps(exc)
        return exc
    except Exception:  # noqa: BLE001 - any pickling failure means: send the text instead
        return "".join(traceback.format_exception(exc))


def _revive(payload) -> BaseException:
    if isinstance(payload, BaseException):
        return payload
    return WorkerError(f"a task failed in a worker process: {payload.strip().splitlines()[-1]}")


def _die_with_parent() -> None:
    """Linux: the kernel kills this process when the parent (the thread that forked it) dies."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass


def _watch_parent(parent: int) -> None:
    """Exit when the parent is gone (killed without a chance to stop its workers, e.g. SIGKILL)."""
    def watch():
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="cdpm-parent-watch").start()
