"""A reader that closes stdout early (``cdpm-nlp ... | head -c 20``) loses the rest of the printout,
never the files: they are complete and committed, the exit code is the command's own, and Python
prints no "Exception ignored ... BrokenPipeError" at exit. Real processes, stdout closed at once."""
import json
import os
import re
import subprocess
import sys

import pytest

from .conftest import HANG_GUARD_S, SCENARIOS

pytestmark = pytest.mark.slow
NOISE = ("Traceback", "Exception ignored", "BrokenPipeError", "Error")


def _line_path(tmp_path, start, end, n=21):
    f = tmp_path / "line.csv"
    rows = [(k / (n - 1), start[0] + (end[0] - start[0]) * k / (n - 1), start[1] + (end[1] - start[1]) * k / (n - 1))
            for k in range(n)]
    f.write_text("t,x,y\n" + "".join(f"{t!r},{x!r},{y!r}\n" for t, x, y in rows))
    return f


def _closed_stdout(args, cwd, buffered: bool, stderr_too: bool = False):
    """Run the CLI with the read end of its stdout closed before it writes anything: (exit code, stderr)."""
    env = dict(os.environ)
    env.pop("PYTHONUNBUFFERED", None)
    if not buffered:  # every print reaches the pipe during the command (the reported case)
        env["PYTHONUNBUFFERED"] = "1"
    p = subprocess.Popen([sys.executable, "-m", "cdpm_nlp.cli", *map(str, args)], cwd=cwd, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT if stderr_too else subprocess.PIPE,
                         text=True)
    p.stdout.close()  # like `| head -c 0`: the reader is gone before the first byte
    try:
        err = "" if stderr_too else p.stderr.read()
        p.wait(timeout=HANG_GUARD_S)
    finally:
        if p.poll() is None:
            p.kill()
    if p.stderr is not None:
        p.stderr.close()
    return p.returncode, err


def _no_noise(err: str) -> bool:
    return not any(word in err for word in NOISE)


def _complete_report(folder, data=()):
    """Every figure report.md shows exists, every JSON file parses, no temporary file is left."""
    text = (folder / "report.md").read_text(encoding="utf-8")
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert figures and all((folder / f).stat().st_size > 0 for f in figures), figures
    for f in folder.glob("*.json"):
        json.loads(f.read_text(encoding="utf-8"))
    for name in data:
        assert len((folder / name).read_text(encoding="utf-8").splitlines()) >= 2, name
    assert not [p.name for p in folder.iterdir() if p.name.startswith(".") or p.name.endswith(".tmp")]


@pytest.mark.parametrize("scenario, target, buffered", [("csb.yaml", ("0.5", "-1.2125"), False),
                                                        ("planar_rigid4.yaml", ("2", "1.5"), True)])
def test_ik_files_survive_a_closed_stdout(tmp_path, scenario, target, buffered):
    code, err = _closed_stdout(["ik", SCENARIOS / scenario, "--target", *target, "--json", "--plot", "p.png",
                                "--csv", "p.csv"], tmp_path, buffered)
    assert code == 0 and _no_noise(err), err  # reached: the command's own exit code
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = (tmp_path / "p.csv").read_text().splitlines()
    assert rows[0].startswith("cable,") and len(rows) == 1 + 4  # both robots have 4 cables
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.csv", "p.png"]


@pytest.mark.parametrize("scenario, start, end, buffered, stderr_too",
                         [("csb.yaml", (0.5, -1.2125), (0.6, -1.25), False, True),  # stderr to the same pipe
                          ("planar_rigid4.yaml", (1.8, 1.4), (2.2, 1.6), True, False)])
def test_path_report_survives_a_closed_stdout(tmp_path, scenario, start, end, buffered, stderr_too):
    path = _line_path(tmp_path, start, end)
    code, err = _closed_stdout(["path", SCENARIOS / scenario, path, "--out", "D", "--json"], tmp_path, buffered,
                               stderr_too)
    assert code == 0 and _no_noise(err), err
    _complete_report(tmp_path / "D", ("path.csv",))
    assert json.loads((tmp_path / "D" / "path.json").read_text())["summary"]["reached"] == 21


@pytest.mark.parametrize("scenario, grid, buffered",
                         [("csa.yaml", ("0.2", "1.8", "3", "-1.6", "-0.6", "3"), True),
                          ("planar_rigid4.yaml", ("1.5", "2.5", "3", "1", "2", "2"), False)])
def test_workspace_report_survives_a_closed_stdout(tmp_path, scenario, grid, buffered):
    code, err = _closed_stdout(["workspace", SCENARIOS / scenario, "--grid", *grid, "--jobs", "1", "--out", "D"],
                               tmp_path, buffered)
    assert code == 0 and _no_noise(err), err
    _complete_report(tmp_path / "D", ("workspace.csv",))


@pytest.mark.parametrize("scenario, data, buffered", [("csa.yaml", ("positions.csv", "cables.csv"), False),
                                                      ("planar_rigid4.yaml", ("targets.csv",), True)])
def test_run_report_survives_a_closed_stdout(tmp_path, scenario, data, buffered):
    code, err = _closed_stdout(["run", SCENARIOS / scenario, "--no-workspace", "--out", "D"], tmp_path, buffered)
    assert code == 0 and _no_noise(err), err
    _complete_report(tmp_path / "D", (*data, "sag_cost.csv"))
    assert not (tmp_path / "D" / "workspace.csv").exists()
