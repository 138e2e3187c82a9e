"""Outputs are never half-written: atomic writes, interrupted runs, reruns give the same files."""
import os
import signal
import subprocess
import sys
import time

import pytest

from cdpm_nlp.cli.main import main
from cdpm_nlp.errors import OutputError
from cdpm_nlp.io import atomic_write, write_text

from .conftest import HANG_GUARD_S, SCENARIOS, live_processes, wait_until

CSA = str(SCENARIOS / "csa.yaml")


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "a.txt"
    write_text(target, "old\n")

    def boom(p):
        p.write_text("half")
        raise RuntimeError("writer failed")

    with pytest.raises(RuntimeError):
        atomic_write(target, boom)
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_unwritable_output_is_a_one_line_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = main(["workspace", CSA, "--grid", "0.2", "1.8", "2", "-1.5", "-1.0", "2", "--jobs", "1",
                 "--quiet", "--out", str(blocker / "sub")])
    err = capsys.readouterr().err
    assert code != 0 and err.count("\n") == 1 and "Traceback" not in err
    with pytest.raises(OutputError):
        write_text(blocker / "sub" / "x.txt", "y")


def test_rerun_gives_identical_files(tmp_path):
    args = ["workspace", CSA, "--grid", "0", "2", "5", "-2", "-0.4", "3", "--jobs", "1", "--quiet"]
    assert main(args + ["--out", str(tmp_path / "a")]) == 0
    assert main(args + ["--out", str(tmp_path / "b")]) == 0
    for name in ("workspace.csv", "workspace_boundary.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_ctrl_c_leaves_previous_results_intact(tmp_path, jobs):
    out = tmp_path / "out"
    out.mkdir()
    (out / "workspace.csv").write_text("previous\n")
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.Popen([sys.executable, "-m", "cdpm_nlp.cli", "workspace", CSA, "--grid", "0", "2", "151",
                          "-2.2", "-0.2", "151", "--jobs", jobs, "--quiet", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                         start_new_session=True)
    time.sleep(4.0)
    assert p.poll() is None, "the sweep finished before it could be interrupted"
    os.killpg(p.pid, signal.SIGINT)  # like Ctrl-C in a terminal: the whole process group
    _, err = p.communicate(timeout=HANG_GUARD_S)
    assert p.returncode == 130
    assert "interrupted" in err and "Traceback" not in err
    assert (out / "workspace.csv").read_text() == "previous\n"
    assert sorted(x.name for x in out.iterdir()) == ["workspace.csv"]


def test_json_of_non_finite_numbers_is_strict():
    """A failed solve can carry inf errors and NaN eigenvalues: the JSON stays valid (null)."""
    import json

    import numpy as np

    from cdpm_nlp.io import to_json

    text = to_json({"err": float("inf"), "eig": np.array([np.nan, 1.0]), "n": np.int64(3), "ok": np.bool_(True)})
    assert json.loads(text) == {"err": None, "eig": [None, 1.0], "n": 3, "ok": True}


def _children(pid: int) -> list[int]:
    return live_processes(1, pid)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_exit_when_the_parent_is_killed(tmp_path):
    """SIGKILL leaves the pool no chance to stop its workers; they notice and exit by themselves."""
    cmd = [sys.executable, "-m", "cdpm_nlp.cli", "workspace", CSA, "--grid", "0", "2", "61", "-2.2", "-0.2", "61",
           "--jobs", "2", "--quiet", "--out", str(tmp_path / "out")]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers: list[int] = []

    def started() -> bool:
        workers[:] = _children(proc.pid)
        return len(workers) >= 2 or proc.poll() is not None

    wait_until(started)
    assert len(workers) >= 2, "the workers did not start"
    proc.kill()
    proc.wait()
    assert wait_until(lambda: not any(os.path.exists(f"/proc/{w}") and _alive(w) for w in workers)), \
        "orphaned workers still run"


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_written_files_have_the_usual_mode(tmp_path):
    """Atomic writes go through mkstemp (mode 0600); the result gets a new file's usual mode."""
    mask = os.umask(0o022)
    try:
        path = write_text(tmp_path / "r.txt", "x\n")
    finally:
        os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o644


def test_output_batch_is_all_or_nothing(tmp_path):
    """The CLI runs each command in one batch: a failure after some files were written changes none."""
    from cdpm_nlp.io import output_batch

    (tmp_path / "a.txt").write_text("old a\n")
    with pytest.raises(RuntimeError):
        with output_batch():
            write_text(tmp_path / "a.txt", "new a\n")
            write_text(tmp_path / "new" / "deeper" / "b.txt", "new b\n")
            assert (tmp_path / "a.txt").read_text() == "old a\n"  # held back until the batch ends
            raise RuntimeError("the third file failed")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]  # no temporary file, no new folder
    assert (tmp_path / "a.txt").read_text() == "old a\n"
    with output_batch():
        write_text(tmp_path / "a.txt", "new a\n")
        write_text(tmp_path / "new" / "b.txt", "new b\n")
    assert (tmp_path / "a.txt").read_text() == "new a\n" and (tmp_path / "new" / "b.txt").read_text() == "new b\n"


def _fails(i):
    if i == 3:
        raise OutputError(f"task {i} failed")
    return i * i


def _dies(i):
    if i == 2:
        os._exit(7)
    time.sleep(0.01)
    return i


def test_process_map_keeps_order_and_stops_on_errors():
    from cdpm_nlp.workspace.pool import WorkerError, pmap

    seen = []
    assert pmap(abs, range(-20, 0), 2, on_result=seen.append) == list(range(20, 0, -1))
    assert sorted(seen) == list(range(1, 21))
    with pytest.raises(OutputError, match="task 3 failed"):  # the task's own exception
        pmap(_fails, range(8), 2)
    with pytest.raises(WorkerError, match="died"):  # a dead worker stops the map, it does not hang
        pmap(_dies, range(3), 3)
