"""Atomic file output: write to a temporary file in the same folder, then rename over the target.

Inside ``output_batch()`` (the CLI runs every command in one) the renames wait for the batch's
end: a command that fails or is interrupted halfway changes no file at all, and one that completes
renames all its files at once (and removes the files of its own report that it no longer writes,
``retire``), with Ctrl-C held back for those few milliseconds. Every temporary file is known from
the moment it exists, so an interrupted CLI process (``shutdown``) deletes them all.
"""
from __future__ import annotations

import json
import math
import os
import secrets
from contextlib import contextmanager
from pathlib import Path
from typing import Callable

import numpy as np

from cdpm_nlp.errors import OutputError
from cdpm_nlp.shutdown import held

_TEMPS: set[Path] = set()  # every temporary file that exists now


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
    except OSError as exc:
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    tmp_path = _temporary(path)
    try:
        writer(tmp_path)
        os.chmod(tmp_path, 0o666 & ~_umask())  # created 0600 (as by mkstemp): give a new file's usual mode
        if _BATCH:
            _BATCH[-1].staged.append((tmp_path, path))
            return path
        os.replace(tmp_path, path)
        _TEMPS.discard(tmp_path)
    except OSError as exc:
        _unlink(tmp_path)
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    except BaseException:
        _unlink(tmp_path)
        raise
    return path


def _temporary(path: Path) -> Path:
    """A new empty file ``.NAME.XXXXXXXX.tmp`` beside ``path``, in ``_TEMPS`` before it exists (an
    interrupted process deletes what is there, whenever the interrupt comes)."""
    for _ in range(100):
        tmp = path.parent / f".{path.name}.{secrets.token_hex(4)}.tmp"
        _TEMPS.add(tmp)
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
            return tmp
        except FileExistsError:  # not ours: try another name
            _TEMPS.discard(tmp)
        except OSError as exc:
            _TEMPS.discard(tmp)
            raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
        except BaseException:
            _unlink(tmp)
            raise
    raise OutputError(f"{path}: cannot write: no free temporary file name in {path.parent}")


def _unlink(tmp: Path) -> None:
    """Delete a temporary file, as far as possible (a clean-up: an error here must not hide the cause)."""
    try:
        tmp.unlink(missing_ok=True)
    except OSError:
        pass
    _TEMPS.discard(tmp)


def retire(folder: str | os.PathLike, names) -> None:
    """The files ``folder/NAME`` (``names``: a command's own report files) that this output batch
    does not write are stale results of an earlier run: they are deleted when the batch commits,
    with its renames. Nothing else in the folder is touched, nor a NAME that is a folder. Outside
    a batch nothing is removed (there is no record of what was written)."""
    if _BATCH:
        _BATCH[-1].retired += [Path(folder) / name for name in names]


def discard_all() -> None:
    """Delete every temporary file and the new folders of the batch (an interrupted process)."""
    for tmp in list(_TEMPS):
        _unlink(tmp)
    for batch in _BATCH:
        batch.abort()


class _Batch:
    """The renames and new folders of one ``output_batch``."""

    def __init__(self) -> None:
        self.staged: list[tuple[Path, Path]] = []  # (temporary file, target)
        self.created: list[tuple[Path, Path]] = []  # (new folder, its topmost new ancestor)
        self.retired: list[Path] = []  # files of a command's report, deleted at the commit unless written

    def abort(self) -> None:
        for tmp, _ in self.staged:
            _unlink(tmp)
        for folder, top in reversed(self.created):
            _remove_empty(folder, top)

    def commit(self, then: Callable[[], None] | None = None) -> None:
        """Rename every staged file and delete the retired ones; ``then()`` runs before Ctrl-C is
        let through again (a Ctrl-C during these few milliseconds is dropped: the command completed)."""
        with held(drop=True):  # a Ctrl-C now would leave half the files renamed: it waits, then is dropped
            for i, (tmp, path) in enumerate(self.staged):
                try:
                    os.replace(tmp, path)
                    _TEMPS.discard(tmp)
                except OSError as exc:
                    for t, _ in self.staged[i:]:
                        _unlink(t)
                    raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
            written = {os.path.abspath(p) for _, p in self.staged}
            for path in self.retired:
                if os.path.abspath(path) not in written and (path.is_symlink() or path.is_file()):
                    try:
                        path.unlink()
                    except OSError as exc:
                        raise OutputError(f"{path}: cannot remove this stale result of an earlier run: "
                                          f"{exc.strerror or exc}") from None
            if then is not None:
                then()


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
    try:  # the batch stays listed until it is done: an interrupted process discards what it holds
        try:
            yield
        except BaseException:
            batch.abort()
            raise
        batch.commit(then)
    finally:
        _BATCH.pop()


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
