"""How the ``cdpm-nlp`` process ends: Ctrl-C at any moment, and a reader that closes stdout early.

Ctrl-C: the CLI process owns SIGINT. Its handler never raises inside C code (CasADi calls
PyErr_CheckSignals inside IPOPT and turns an exception raised there into its own warning; an
exception raised inside NumPy's ``__array__`` conversion of a CasADi matrix becomes SystemError).
It kills the pool's workers, deletes every temporary file and new folder of the output batch,
prints one line and ends the process with exit code 130 (``os._exit``: nothing else runs). Inside
``held()`` (the batch's final renames) the handler only takes note, and the end of the block
decides. This module imports nothing of the package, so it can take over before the heavy imports.

A closed stdout (``| head``): the results are complete, so the files are still committed and the
exit code is the command's own; what could not be printed is dropped silently (the stream is
pointed at the null device, as the Python docs advise for SIGPIPE). The same holds for stderr.
"""
from __future__ import annotations

import os
import shutil
import signal
import sys
import threading
from contextlib import contextmanager

MESSAGE = "cdpm-nlp: interrupted before the results were written; previous result files are unchanged"
EXIT_INTERRUPT = 130

_state = {"mode": None, "owner": 0, "held": 0, "pending": False}
_DIRS: set[str] = set()  # temporary folders to remove when the process is interrupted (compiler builds)


def take_over() -> None:
    """The CLI process: Ctrl-C ends it cleanly (exit 130, one line), stdout/stderr may be closed by
    the reader. Call from the main thread before the heavy imports; calling again does nothing."""
    if _state["mode"] == "exit" or threading.current_thread() is not threading.main_thread():
        return
    _install("exit")
    for name in ("stdout", "stderr"):
        stream = getattr(sys, name)
        if stream is not None and not isinstance(stream, _Guarded):
            setattr(sys, name, _Guarded(stream))


def raise_on_interrupt() -> None:
    """Code calling the CLI from Python: Ctrl-C raises KeyboardInterrupt (but not inside ``held()``)."""
    if _state["mode"] != "exit" and threading.current_thread() is threading.main_thread():
        _install("raise")


def _install(mode: str) -> None:
    _state.update(mode=mode, owner=os.getpid())
    signal.signal(signal.SIGINT, _on_sigint)


def _on_sigint(signum, frame) -> None:  # pragma: no cover - exercised through the CLI in subprocesses
    if os.getpid() != _state["owner"]:  # a forked worker before it ignores SIGINT: the parent handles it
        return
    if _state["held"]:
        _state["pending"] = True
        return
    _interrupt()


# modules this one reaches by name, once they are loaded (importing them here would load CasADi):
# the solvers' interrupt flag, and the clean-ups of the workers and of the output batch
STATUS = "compiled.status"
CLEANUPS = (("workspace.pool", "kill_workers"), ("io", "discard_all"))


def _interrupt() -> None:
    if _state["mode"] == "exit":
        _exit_now()
    status = sys.modules.get(f"{__package__}.{STATUS}")  # loaded: it installed this mode
    if status is not None:
        status.INTERRUPTED.set()  # the solvers turn a Ctrl-C that CasADi caught back into KeyboardInterrupt
    raise KeyboardInterrupt


def _exit_now() -> None:  # pragma: no cover - ends the process
    """Kill the workers, discard the batch's files and folders, print the line, exit 130."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not cut the clean-up short
    for module, cleanup in CLEANUPS:
        mod = sys.modules.get(f"{__package__}.{module}")  # not imported: nothing of it to clean up
        try:
            if mod is not None:
                getattr(mod, cleanup)()
        except OSError:  # nothing may stop the exit
            pass
    for d in list(_DIRS):
        shutil.rmtree(d, ignore_errors=True)
    err = sys.stderr
    fresh = getattr(err, "at_line_start", True)  # else a progress line is open: end it first
    try:
        if err is not None:
            err.flush()  # what a progress line left in the buffer goes before the message
    except (OSError, RuntimeError, ValueError):  # stderr closed, or the main thread was inside its write
        pass
    try:  # os.write, not print(): the main thread may be inside a write to stderr
        os.write(2, (("" if fresh else "\n") + MESSAGE + "\n").encode())
    except OSError:
        pass
    os._exit(EXIT_INTERRUPT)


@contextmanager
def held(drop: bool = False):
    """Ctrl-C waits until the block ends (its work is all-or-nothing); then it takes effect, unless
    ``drop`` (the block completed the command: a late Ctrl-C has nothing left to interrupt)."""
    _state["held"] += 1
    ok = False
    try:
        yield
        ok = True
    finally:
        _state["held"] -= 1
        if not _state["held"] and _state["pending"]:
            _state["pending"] = False
            if not (drop and ok) and _state["mode"] is not None:
                _interrupt()


@contextmanager
def removed_if_interrupted(folder: str | os.PathLike):
    """A temporary folder that an interrupted process must not leave behind."""
    key = os.fspath(folder)
    _DIRS.add(key)
    try:
        yield
    finally:
        _DIRS.discard(key)


class _Guarded:
    """A text stream whose reader may go away: BrokenPipeError points it at the null device."""

    def __init__(self, stream) -> None:
        self._stream = stream
        self.closed_by_reader = False
        self.at_line_start = True  # the last text written ended a line (set before the write)

    def write(self, text: str) -> int:
        if text:
            self.at_line_start = text.endswith("\n")
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            self._divert()
            return len(text)

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            self._divert()

    def _divert(self) -> None:
        self.closed_by_reader = True
        try:
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, self._stream.fileno())  # what is still buffered goes there too, at exit
            os.close(null)
        except (OSError, ValueError):
            pass

    def __getattr__(self, name: str):
        return getattr(self._stream, name)
