"""Compiled CasADi functions: C generated once, compiled by the system C compiler, cached on disk.

CasADi evaluates an SX function on its virtual machine; the same function generated as C and
compiled runs 3-5x faster (the Newton loops of the direct and inverse solvers call a few such
functions per iteration). ``compiled(fn)`` returns the compiled function, or ``fn`` itself when
compilation is switched off (``CDPM_NLP_JIT=0``) or impossible (no compiler, a failed build).

- Compiler: ``CDPM_NLP_CC``, else ``CC``, else ``cc``; flags ``-O1`` (a second or two per function
  on first use; -O2 buys ~5 % more for ~40 % longer builds).
- Cache: ``CDPM_NLP_CACHE``, else ``$XDG_CACHE_HOME/cdpm_nlp``, else ``~/.cache/cdpm_nlp``; one
  shared library per function, named by a hash of its C source, the compiler, the flags and
  CasADi's version, so a changed expression never loads a stale build. Builds are written to a
  temporary file and renamed, under a per-function lock, so concurrent processes (``--jobs``)
  build each function once.
- First use on a machine compiles about 10 functions per cable count (10-20 s); later runs load them.
- The generated code performs the virtual machine's operations in the same order, so answers agree
  with the uncompiled functions (tests compare both).
"""
from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Callable

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

import casadi as ca

FLAGS = ("-O1", "-shared", "-fPIC")
# large functions (the KKT systems of body robots: ~0.7 MB of C) build at -Og: about 6 s instead of
# 20 at -O1, as fast as -O1 (CoGiRo's KKT function: 10.5 us per call, -O0 21.7 us, -O1 11.1 us) and
# half -O0's code size, which is what a warm solve after other work pays for (measured: CoGiRo's
# warm IK 1.55-2.2 ms at -O0, 1.31-1.35 ms at -Og, each after cold solves and a DK)
QUICK_FLAGS = ("-Og", "-shared", "-fPIC")
_lock = threading.Lock()
# CasADi's expression graphs must not be built from several threads at once (a segmentation fault
# in the threaded Dask sweep, building NLPs in three worker threads): solvers are built under this
BUILD_LOCK = threading.RLock()
_memo: dict[tuple[int, bool], tuple[ca.Function, ca.Function]] = {}
_stats = {"compiled": 0, "loaded": 0, "failed": 0, "last_error": ""}
_notice: Callable[[], None] | None = None


def on_first_compile(callback: Callable[[], None] | None) -> None:
    """Have ``callback()`` called once, just before this process compiles its first function (a cache
    miss; loading a cached build is silent). The CLI prints a progress line with it."""
    global _notice
    _notice = callback


def _announce() -> None:
    global _notice
    callback, _notice = _notice, None
    if callback is not None:
        callback()


def enabled() -> bool:
    """Is compilation switched on (``CDPM_NLP_JIT`` not 0/false/no/off) and a compiler found?"""
    if os.environ.get("CDPM_NLP_JIT", "1").strip().lower() in ("0", "false", "no", "off"):
        return False
    return _compiler() is not None


def _compiler() -> str | None:
    cc = os.environ.get("CDPM_NLP_CC") or os.environ.get("CC") or "cc"
    return shutil.which(cc)


def cache_dir() -> Path:
    """Where compiled functions are kept."""
    if os.environ.get("CDPM_NLP_CACHE"):
        return Path(os.environ["CDPM_NLP_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "cdpm_nlp"


def status() -> dict:
    """Whether compilation is on, the compiler and cache, and counts of this process's builds."""
    return {"enabled": enabled(), "compiler": _compiler(), "flags": " ".join(FLAGS),
            "cache": str(cache_dir()), **_stats}


def compiled(fn: ca.Function, quick: bool = False) -> ca.Function:
    """``fn`` compiled to C (memoised per process, cached on disk), or ``fn`` when that fails;
    ``quick``: with ``QUICK_FLAGS`` (for large functions)."""
    if not enabled():
        return fn
    with _lock:
        hit = _memo.get((id(fn), quick))
        if hit is not None and hit[0] is fn:
            return hit[1]
        out = _build(fn, QUICK_FLAGS if quick else FLAGS)
        _memo[(id(fn), quick)] = (fn, out)  # keeps fn alive, so its id is not reused
        return out


def _source(fn: ca.Function) -> str:
    cg = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
    cg.add(fn)
    return cg.dump()


def _build(fn: ca.Function, flags: tuple[str, ...] = FLAGS) -> ca.Function:
    name = fn.name()
    cc = _compiler()
    # the key: the generated C, the compiler, the flags and CasADi's version. (Not the serialised
    # graph, though a third cheaper: serialising while another thread builds expressions crashed
    # CasADi in the threaded Dask test; code generation reads only the compiled algorithm.)
    source = _source(fn)
    try:
        lib = _cached(name, source, flags, lambda folder, lib: _compile(cc, source, name, folder, lib, flags))
        ext = ca.external(name, str(lib))
        _stats["loaded"] += 1
        return ext
    except (OSError, RuntimeError, subprocess.SubprocessError) as exc:
        _failed(name, exc)
        return fn


def _failed(name: str, exc: Exception) -> None:
    _stats["failed"] += 1
    _stats["last_error"] = f"{name}: {exc}"


def _cached(name: str, key: str, flags: tuple[str, ...], build: Callable[[Path, Path], None]) -> Path:
    """The cached library named by ``key``, the compiler, the flags and CasADi's version; on a
    miss ``build(folder, lib)`` writes it, once across processes (a per-library lock)."""
    digest = hashlib.sha256("\0".join([key, _compiler() or "", *flags, ca.__version__]).encode()).hexdigest()[:24]
    folder = cache_dir()
    lib = folder / f"{name}_{digest}.so"
    if not lib.exists():
        folder.mkdir(parents=True, exist_ok=True)
        with _exclusive(folder / f".{name}_{digest}.lock"):  # one build per library at a time
            if not lib.exists():
                _announce()
                build(folder, lib)
    return lib


@contextmanager
def _exclusive(path: Path):
    """An exclusive lock between processes (POSIX flock; no lock where that is unavailable)."""
    with open(path, "a") as fh:
        if fcntl is not None:
            fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            if fcntl is not None:
                fcntl.flock(fh, fcntl.LOCK_UN)


def shared_library(name: str, key: str, sources: Callable[[], dict[str, str]], quick: bool = True) -> Path | None:
    """A shared library of hand-made C (``export.ctrack``'s exported Newton step), built on first use and
    cached like the functions: ``key`` names its content (the caller hashes whatever determines
    the source, so that a hit needs no source at all), ``sources()`` gives the files by name, the
    first one compiled (the others are headers it includes). None when compilation is off or fails."""
    if not enabled():
        return None
    cc = _compiler()
    flags = QUICK_FLAGS if quick else FLAGS

    def build(folder: Path, lib: Path) -> None:
        files = sources()
        first = next(iter(files))
        _compile(cc, files[first], Path(first).stem, folder, lib, flags, {k: v for k, v in files.items() if k != first})

    try:
        lib = _cached(name, key, flags, build)
        _stats["loaded"] += 1
        return lib
    except (OSError, RuntimeError, subprocess.SubprocessError) as exc:
        _failed(name, exc)
        return None


def _compile(cc: str, source: str, name: str, folder: Path, lib: Path, flags: tuple[str, ...] = FLAGS,
             headers: dict[str, str] | None = None) -> None:
    from cdpm_nlp.shutdown import removed_if_interrupted

    with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as tmp, removed_if_interrupted(tmp):
        c_file = Path(tmp) / f"{name}.c"
        c_file.write_text(source)
        for hname, text in (headers or {}).items():
            (Path(tmp) / hname).write_text(text)
        out = Path(tmp) / "lib.so"
        run = subprocess.run([cc, *flags, str(c_file), "-o", str(out), "-lm"],
                             capture_output=True, text=True, timeout=600)
        if run.returncode != 0:
            raise OSError(f"{cc} failed: {run.stderr.strip().splitlines()[-1:]}")
        os.replace(out, lib)
    _stats["compiled"] += 1
