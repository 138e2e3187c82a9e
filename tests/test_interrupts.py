"""Ctrl-C at any moment of a command: exit 130, one line on stderr (after any progress lines), no
traceback or CasADi warning, no temporary file, no new folder, the previous results unchanged; a
command the signal reaches too late ends as it would have, with its files complete. Real CLI
processes, interrupted after seeded random delays spread over each command's run time."""
import math
import os
import random
import re
import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest

from cdpm_nlp.shutdown import MESSAGE

from .conftest import HANG_GUARD_S, SCENARIOS, live_processes, wait_until

LINUX = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
# per command: at most TRIALS interrupts, fewer once BUDGET_S is spent (at least 2); more: CDPM_INTERRUPT_TRIALS=20
TRIALS = int(os.environ.get("CDPM_INTERRUPT_TRIALS", "3"))
BUDGET_S = 10.0 if "CDPM_INTERRUPT_TRIALS" not in os.environ else float("inf")


def _handler_in_place(pid: int) -> bool:
    """cli.py takes SIGINT over before it imports NumPy: NumPy loaded means the handler is there
    (what comes before is the interpreter's own start, which no program controls)."""
    try:
        with open(f"/proc/{pid}/maps") as fh:
            return "_multiarray_umath" in fh.read()
    except OSError:
        return False


def _group(pgid: int) -> list[int]:
    """Live (not zombie) processes of the process group ``pgid``."""
    return live_processes(2, pgid)


def _start(args, cwd):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.Popen([sys.executable, "-m", "cdpm_nlp.cli", *map(str, args)], cwd=cwd, env=env, text=True,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    while not _handler_in_place(p.pid) and p.poll() is None:
        time.sleep(0.002)
    return p, time.monotonic()


def _finish(p):
    try:
        out, err = p.communicate(timeout=HANG_GUARD_S)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    return out, err


def _snapshot(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir()} if folder.exists() else None


def _shape(line: str, folder) -> str:
    """A progress line with its numbers and output folder blanked out."""
    return re.sub(r"[-+0-9.e]+", "#", line.replace(str(folder), "OUT"))


def _leftovers(root):
    return [str(p) for p in root.rglob("*") if p.name.endswith(".tmp") or p.name.startswith(".")]


def _path_csv(tmp_path):
    f = tmp_path / "walk.csv"
    rows = [(k / 20, 1.6 + 0.8 * k / 40, 1.2 + 0.3 * math.sin(k / 5)) for k in range(41)]
    f.write_text("t,x,y\n" + "".join(f"{t!r},{x!r},{y!r}\n" for t, x, y in rows))
    return f


def _command(name, tmp_path, out):
    """(arguments, output folder) of one command writing into ``out``."""
    if name == "path":
        return ["path", SCENARIOS / "planar_rigid4.yaml", _path_csv(tmp_path), "--out", out], out
    if name == "workspace":
        return ["workspace", SCENARIOS / "csa.yaml", "--grid", "0", "2", "6", "-2", "-0.4", "5", "--jobs", "2",
                "--out", out], out
    if name == "ik":
        return ["ik", SCENARIOS / "csb.yaml", "--target", "0.5", "-1.2125", "--plot", out / "p.png", "--csv",
                out / "p.csv"], out
    return ["run", SCENARIOS / "planar_rigid4.yaml", "--no-workspace", "--out", out], out


@pytest.mark.slow
@LINUX
@pytest.mark.parametrize("name", ["path", "workspace", "ik", "run"])
def test_ctrl_c_at_any_moment(tmp_path, name):
    rng = random.Random(f"ctrl-c {name}")
    old = tmp_path / "old"
    args, _ = _command(name, tmp_path, old)
    p, t0 = _start(args, tmp_path)  # the reference run: its files are the previous results of the trials
    out, err = _finish(p)
    runtime = time.monotonic() - t0
    own_code = p.returncode
    assert own_code in (0, 3) and "Traceback" not in err, err
    progress = {_shape(line, old) for line in err.splitlines()}
    previous = _snapshot(old)
    assert previous
    began = time.monotonic()
    for k in range(TRIALS):
        if k >= 2 and time.monotonic() - began > BUDGET_S:
            break
        fresh = k % 2 == 1  # every other trial writes into a folder that does not exist yet
        target = tmp_path / f"new{k}" / "deeper" if fresh else old
        args, _ = _command(name, tmp_path, target)
        delay = rng.uniform(0.0, 1.1 * runtime)
        p, _ = _start(args, tmp_path)
        time.sleep(delay)
        if name == "workspace" and k % 2 == 0:
            p.send_signal(signal.SIGINT)  # the parent alone: it must stop its workers itself
        else:
            os.killpg(p.pid, signal.SIGINT)  # like Ctrl-C in a terminal: the whole process group
        out, err = _finish(p)
        what = f"trial {k} ({name}, SIGINT after {delay:.2f} s of {runtime:.2f} s): exit {p.returncode}\n{err}"
        lines = [line for line in err.splitlines() if line.strip() and _shape(line, target) not in progress]
        assert "Traceback" not in err + out and "WARNING" not in err + out, what
        assert wait_until(lambda: not _group(p.pid), 0.05), f"{what}\nprocesses of the command still run"
        assert not _leftovers(tmp_path), f"{what}\n{_leftovers(tmp_path)}"
        if p.returncode == 130:
            assert lines == [MESSAGE], what
            if fresh:
                assert not (tmp_path / f"new{k}").exists(), f"{what}\na new folder was left"
            else:
                assert _snapshot(target) == previous, f"{what}\nthe previous results changed"
        else:  # finished before the signal took effect: as an uninterrupted run
            assert p.returncode == own_code and lines == [], what
            assert sorted(_snapshot(target)) == sorted(previous), what
            if not fresh:
                previous = _snapshot(target)


# The two ways a Ctrl-C that raises KeyboardInterrupt from the signal handler goes wrong, made
# deterministic: a command of the real CLI (its main(), in a process of its own) whose work is
# an endless IPOPT solve, or NumPy conversions of a CasADi matrix, and a SIGINT from a timer.
_SCRIPT = """
import os, signal, sys, threading, time
import casadi as ca
import numpy as np
import cdpm_nlp.cli.main as cli
from cdpm_nlp.compiled.status import check_interrupted

def ipopt(args):  # CasADi checks for signals inside IPOPT (PyErr_CheckSignals) and warns about an exception
    x = ca.SX.sym("x", 300)
    f = ca.sum1(100 * (x[1:] - x[:-1] ** 2) ** 2 + (1 - x[:-1]) ** 2)
    solver = ca.nlpsol("s", "ipopt", {"x": x, "f": f}, {"ipopt.print_level": 0, "ipopt.sb": "yes",
                       "print_time": False, "ipopt.max_iter": 10 ** 6, "ipopt.tol": 1e-300})
    threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60:
        solver(x0=np.full(300, -1.2))
        check_interrupted()  # as the tool's solvers do after every solve
    return 0

def array(args):  # an exception raised inside DM.__array__ becomes SystemError
    d = ca.DM.rand(200, 200)
    threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60:
        np.asarray(d)
    return 0

cli.COMMANDS["validate"] = {"ipopt": ipopt, "array": array}[sys.argv[1]]
sys.argv = ["cdpm-nlp", "validate", "any.yaml"]
sys.exit(cli.main())
"""


@pytest.mark.parametrize("where", ["ipopt", "array"])
def test_ctrl_c_inside_casadi_is_one_line(tmp_path, where):
    script = tmp_path / "command.py"
    script.write_text(textwrap.dedent(_SCRIPT))
    run = subprocess.run([sys.executable, str(script), where], capture_output=True, text=True,
                         timeout=HANG_GUARD_S)
    assert run.returncode == 130, run.stderr
    assert run.stderr == MESSAGE + "\n" and run.stdout == ""


def test_ctrl_c_during_the_final_renames_waits_and_is_dropped(tmp_path, monkeypatch):
    """The renames at a batch's end are all or nothing, even when the signal reaches another thread
    of the process (BLAS, IPOPT) than the one renaming, and a Ctrl-C then changes nothing: the
    command has completed."""
    from cdpm_nlp import io
    from cdpm_nlp.compiled.status import install_interrupt_handler

    for k in range(4):
        (tmp_path / f"r{k}.txt").write_text("old\n")
    previous = signal.getsignal(signal.SIGINT)
    stop = threading.Event()
    helper = threading.Thread(target=stop.wait)  # a thread that does not block SIGINT
    helper.start()
    real, renamed = os.replace, []

    def replace(src, dst):
        renamed.append(dst)
        if len(renamed) == 2:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # delivered, to whichever thread, before the next rename
        real(src, dst)

    try:
        install_interrupt_handler()
        monkeypatch.setattr(io.os, "replace", replace)
        with io.output_batch():
            for k in range(4):
                io.write_text(tmp_path / f"r{k}.txt", "new\n")
    except KeyboardInterrupt:
        pytest.fail(f"Ctrl-C cut the renames short after {len(renamed) - 1} of 4 files")
    finally:
        monkeypatch.undo()
        signal.signal(signal.SIGINT, previous)
        stop.set()
        helper.join()
    assert [(tmp_path / f"r{k}.txt").read_text() for k in range(4)] == ["new\n"] * 4
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"r{k}.txt" for k in range(4)]


def test_the_modules_the_interrupt_handler_reaches_by_name_exist():
    # shutdown finds the solvers' flag and the clean-ups by module name (importing them would load
    # CasADi before Ctrl-C is owned): a name that no longer exists would silently skip them
    import importlib

    from cdpm_nlp import shutdown

    assert hasattr(importlib.import_module(f"cdpm_nlp.{shutdown.STATUS}"), "INTERRUPTED")
    for module, cleanup in shutdown.CLEANUPS:
        assert callable(getattr(importlib.import_module(f"cdpm_nlp.{module}"), cleanup))
