"""Atomic file output: write to a temporary file in the same folder, then rename over the target.

Inside ``output_batch()`` (the CLI runs every command in one) the renames wait for the batch's
end: a command that fails or is interrupted halfway changes no file at all, and one that completes
renames all its files at once, with Ctrl-C held back for those few milliseconds.
"""
from __future__ import annotations

import json
import math
import os
import signal
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Callable

import numpy as np

from .errors import OutputError


def atomic_write(path: str | os.PathLike, writer: Callable[[Path], None]) -> Path:
    """Call ``writer(tmp_path)`` and rename the result to ``path``; nothing is left on failure."""
    path = Path(path)
    try:
        if _BATCH and not path.parent.exists():  # a new folder: removed again if the batch aborts
            top = path.parent
            while not top.parent.exists() and top.parent != top:
                top = top.parent
            _BATCH[-1].created.append((path.parent, top))
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    tmp_path = Path(tmp)
    try:
        writer(tmp_path)
        os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp creates 0600: give a new file's usual mode
        if _BATCH:
            _BATCH[-1].staged.append((tmp_path, path))
            return path
        os.replace(tmp_path, path)
    except OSError as exc:
        tmp_path.unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    return path


class _Batch:
    """The renames and new folders of one ``output_batch``."""

    def __init__(self) -> None:
        self.staged: list[tuple[Path, Path]] = []  # (temporary file, target)
        self.created: list[tuple[Path, Path]] = []  # (new folder, its topmost new ancestor)

    def abort(self) -> None:
        for tmp, _ in self.staged:
            tmp.unlink(missing_ok=True)
        for folder, top in reversed(self.created):
            _remove_empty(folder, top)

    def commit(self, then: Callable[[], None] | None = None) -> None:
        """Rename every staged file; ``then()`` runs before Ctrl-C is let through again."""
        block = hasattr(signal, "pthread_sigmask") and bool(self.staged)
        if block:  # a Ctrl-C now would leave half the files renamed: take it after the renames
            old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            for i, (tmp, path) in enumerate(self.staged):
                try:
                    os.replace(tmp, path)
                except OSError as exc:
                    for t, _ in self.staged[i:]:
                        t.unlink(missing_ok=True)
                    raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
            if then is not None:
                then()
        finally:
            if block:
                if hasattr(signal, "sigtimedwait") and signal.SIGINT not in old:
                    signal.sigtimedwait({signal.SIGINT}, 0)  # the command completed: drop a late Ctrl-C
                signal.pthread_sigmask(signal.SIG_SETMASK, old)


_BATCH: list[_Batch] = []


@contextmanager
def output_batch(then: Callable[[], None] | None = None):
    """Hold back the renames of every ``atomic_write`` inside until the block ends without an
    exception; otherwise delete the temporary files and the folders it created (a nested batch
    joins the outermost). ``then()`` runs right after the renames, with Ctrl-C still held back."""
    if _BATCH:
        yield
        return
    batch = _Batch()
    _BATCH.append(batch)
    try:
        yield
    except BaseException:
        _BATCH.pop()
        batch.abort()
        raise
    _BATCH.pop()
    batch.commit(then)


def _remove_empty(folder: Path, top: Path) -> None:
    """Remove ``folder`` and its parents up to ``top`` while they are empty."""
    try:
        while True:
            if folder.exists():
                if any(folder.iterdir()):
                    return
                folder.rmdir()
            if folder == top or folder.parent == folder:
                return
            folder = folder.parent
    except OSError:
        return


def folder_problem(out: str | os.PathLike, names=()) -> str | None:
    """Why results could not be written into folder ``out`` (files ``names``), or None.

    Checked before a long computation, so that a bad ``--out`` fails at once and writes nothing: it
    must be a folder or not exist yet, its nearest existing ancestor must be a writable folder, and
    none of the files to be written may be a folder."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        return f"{out} is a file, not a folder"
    probe = out
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():  # a file on the way: out/... cannot be created under it
        return f"cannot create {out}: {probe} is a file, not a folder"
    if not os.access(probe, os.W_OK | os.X_OK):
        return f"{probe} is not writable"
    for name in names:
        if (out / name).is_dir():
            return f"{out / name} is a folder, where a result file would be written"
    return None


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text(path: str | os.PathLike, text: str) -> Path:
    return atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


def jsonable(obj):
    """``obj`` with NumPy scalars and arrays as Python values and non-finite numbers as None
    (strict JSON has no NaN or infinity: a failed solve's inf error must still print)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if obj is None or isinstance(obj, str):
        return obj
    return str(obj)


def to_json(obj, indent: int | None = None) -> str:
    return json.dumps(jsonable(obj), indent=indent, allow_nan=False)


def write_json(path: str | os.PathLike, obj) -> Path:
    return write_text(path, to_json(obj, indent=2) + "\n")
