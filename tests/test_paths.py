"""Paths for winch control (`cdpm-nlp path`, `ik --targets`): the speed profile, the scenario's
paths: block, unreachable stretches, closed paths, exact rates, branch checks and the outputs."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from cdpm_nlp import InverseSolver, ScenarioError, parse_scenario
from cdpm_nlp.paths.follow import solve_path
from cdpm_nlp.paths.run import JUMP_FLOOR_M, PathRun, _check_branches
from cdpm_nlp.model.paths import PathSamples, PathSpec, TrapezoidProfile, read_path_csv, sample_path, sample_times

from .conftest import HANG_GUARD_S, SCENARIOS, cli, one_line_error

CSA_TEXT = (SCENARIOS / "csa.yaml").read_text()
CSB_TEXT = (SCENARIOS / "csb.yaml").read_text().split("\npaths:")[0] + "\n"  # the paths below replace its own
PATHS = """
paths:
  upback: {type: polyline, points: [[0.7, -0.6], [0.7, 0.1], [0.7, -0.6]], speed: 1.0, acceleration: 5.0}
  ring: {type: circle, centre: [1.0, -1.6], radius: 0.05, start_angle_deg: 30, direction: cw, speed: 0.2,
         acceleration: 1.0}
  across: {type: line, from: [0.6, -1.5], to: [1.4, -1.3], speed: 0.3, acceleration: 0.6}
  slow: {type: line, from: [0.5, -1.0], to: [1.5, -1.0], speed: 0.0005, acceleration: 0.01}
"""


@pytest.fixture(scope="module")
def scenario_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("scen")
    (d / "csa.yaml").write_text(CSA_TEXT + PATHS)
    (d / "csb.yaml").write_text(CSB_TEXT + PATHS)
    return d


# ---------------------------------------------------------------------------------------------- the profile
@pytest.mark.parametrize("length, speed, acc", [(1.0, 0.2, 0.5), (0.05, 0.5, 1.0), (2.0, 1.0, 1.0), (0.3, 0.3, 0.9)])
def test_trapezoidal_profile_respects_limits_ends_at_rest_and_has_the_length(length, speed, acc):
    p = TrapezoidProfile(length, speed, acc)
    triangular = speed * speed / acc > length
    assert p.triangular == triangular
    T = 2 * math.sqrt(length / acc) if triangular else length / speed + speed / acc
    assert p.duration == pytest.approx(T, rel=1e-14)
    t = np.linspace(0.0, p.duration, 20001)
    s, v, a = p.at(t)
    assert s[0] == 0.0 and s[-1] == length and v[0] == 0.0 and v[-1] == pytest.approx(0.0, abs=1e-15)
    assert np.all(np.diff(s) >= 0) and np.all(v <= speed * (1 + 1e-12)) and np.all(np.abs(a) <= acc)
    assert np.max(v) == pytest.approx(p.peak, rel=1e-3) and (p.peak < speed) == triangular
    dt = t[1] - t[0]
    # the speed is the derivative of s and changes no faster than the acceleration limit
    assert np.max(np.abs(np.diff(v))) <= acc * dt * (1 + 1e-9)
    np.testing.assert_allclose(np.diff(s) / dt, 0.5 * (v[1:] + v[:-1]), atol=acc * dt)


def test_samples_at_the_rate_with_the_last_exactly_at_the_end():
    spec = PathSpec("sq", "polyline", 0.2, 1.0, ((0.8, -1.0), (1.2, -1.0), (1.2, -1.4), (0.8, -1.4)))
    s = sample_path(spec, 100.0)
    T = spec.profile().duration
    assert s.t[0] == 0.0 and s.t[-1] == T and np.all(np.diff(s.t) <= 0.01 + 1e-15)
    np.testing.assert_array_equal(s.t[:-1], np.arange(s.t.size - 1) / 100.0)
    assert tuple(s.position[-1]) == (0.8, -1.4) and tuple(s.position[0]) == (0.8, -1.0)
    assert np.all(s.velocity[[0, -1]] == 0.0)
    assert np.max(np.linalg.norm(s.velocity, axis=1)) <= 0.2 * (1 + 1e-12)
    assert s.length == pytest.approx(1.2, abs=2e-3)  # corners are cut by at most a sample's chord
    assert sample_times(1.0, 10.0).tolist() == [k / 10 for k in range(11)]  # no doubled last sample
    assert sample_times(1.05, 10.0)[-2:].tolist() == [1.0, 1.05]


def test_a_closed_circle_ends_exactly_where_it_starts():
    spec = PathSpec("c", "circle", 0.2, 1.0, centre=(1.0, -1.2), radius=0.3, start_angle_deg=30, direction="cw")
    s = sample_path(spec, 50.0)
    np.testing.assert_array_equal(s.position[-1], s.position[0])
    assert s.position[0] == pytest.approx((1.0 + 0.3 * math.cos(math.pi / 6), -1.2 + 0.15))
    assert s.position[1][1] < s.position[0][1]  # clockwise from 30 degrees: downwards
    half = sample_path(PathSpec("h", "circle", 0.2, 1.0, centre=(0.0, 0.0), radius=1.0, turns=0.5), 10.0)
    assert half.position[-1] == pytest.approx((-1.0, 0.0), abs=1e-15)


# ---------------------------------------------------------------------------------------------- the YAML
@pytest.mark.parametrize("block, message", [
    ("sq: {type: line, from: [0, -1], to: [1, -1], speed: 0, acceleration: 1}", "paths.sq.speed: must be > 0, got 0"),
    ("sq: {type: line, from: [0, -1], to: [1, -1], speed: 1}", "paths.sq.acceleration: missing"),
    ("sq: {type: line, from: [0, -1], to: [0, -1], speed: 1, acceleration: 1}", "paths.sq.to: coincides with from"),
    ("sq: {type: spiral, speed: 1, acceleration: 1}", "paths.sq.type: got spiral"),
    ("sq: {type: circle, centre: [1, -1], radius: 0.1, speed: 1, acceleration: 1, normal: [0, 0, 1]}",
     "paths.sq.normal: unknown key"),
    ("sq: {type: circle, centre: [1, -1], radius: -1, speed: 1, acceleration: 1}", "paths.sq.radius: must be > 0"),
    ("sq: {type: circle, centre: [1, -1], radius: 1, speed: 1, acceleration: 1, direction: up}",
     "paths.sq.direction: must be ccw or cw"),
    ("sq: {type: polyline, points: [[0, -1]], speed: 1, acceleration: 1}", "paths.sq.points: must be a list of at least 2"),
    ("sq: {type: polyline, points: [[0, -1], [1, .nan]], speed: 1, acceleration: 1}", "paths.sq.points[1].y: must be finite"),
    ("sq: {type: polyline, points: [[0, -1], [1, -1], [1, -1]], speed: 1, acceleration: 1}",
     "paths.sq.points[2]: coincides with points[1]"),
    ("'a b': {type: line}", "paths: path names are 1-64 letters"),
])
def test_paths_block_errors_name_the_field(block, message):
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(CSA_TEXT + "paths:\n  " + block + "\n")
    assert str(ei.value).startswith(message), str(ei.value)


def test_paths_block_is_read_in_order(scenario_files, capsys):
    sc = parse_scenario(CSA_TEXT + PATHS)
    assert list(sc.paths) == ["upback", "ring", "across", "slow"]
    assert sc.paths["ring"].direction == "cw" and sc.paths["ring"].turns == 1.0
    code, out, _ = cli(["validate", scenario_files / "csa.yaml"], capsys)
    assert code == 0 and "4 paths" in out


# ---------------------------------------------------------------------------------------------- solving
def test_unreachable_stretch_is_reported_and_the_path_resumes(scenario_files, tmp_path, capsys):
    """CSA, up through the anchors' height and back: the stretch above them is unreachable (no
    anchor above the target), reported with its times and reason; the path is reached after it."""
    out = tmp_path / "out"
    code, stdout, err = cli(["path", scenario_files / "csa.yaml", "upback", "--rate", "20", "--out", out], capsys)
    assert code == 3, err
    assert "unreachable from t = " in stdout and "no anchor lies above" in stdout
    d = json.loads((out / "path.json").read_text())
    sm = d["summary"]
    (st,) = sm["stretches"]
    assert st["status"] == "unreachable" and "no anchor lies above the target" in st["reason"]
    assert sm["unreachable"] == st["samples"] > 0 and sm["failed"] == 0
    assert sm["reached"] + sm["unreachable"] == sm["samples"]
    lines = (out / "path.csv").read_text().splitlines()
    header = lines[0].split(",")
    rows = [dict(zip(header, r.split(","))) for r in lines[1:]]
    assert len(rows) == sm["samples"]
    inside = [r for r in rows if st["start_t_s"] <= float(r["t_s"]) <= st["end_t_s"]]
    assert len(inside) == st["samples"] and all(r["status"] == "unreachable" for r in inside)
    kept = ("t_s", "x_m", "y_m", "status", "branch_jump")
    for r in inside:  # time, position and status kept, every other number empty
        assert float(r["y_m"]) >= -1e-12 and all(r[c] == "" for c in header if c not in kept)
        assert r["branch_jump"] == "0"
    after = [r for r in rows if float(r["t_s"]) > st["end_t_s"]]
    assert after and all(r["status"] == "reached" and float(r["L0_1_m"]) > 0 for r in after)
    # the outputs: units in every header, no timing in path.json, the report names the stretch
    assert header[:3] == ["t_s", "x_m", "y_m"] and header[-3:] == ["sag_error_m", "status", "branch_jump"]
    assert header[3:8] == ["L0_1_m", "dL0dt_1_m_per_s", "tension_end_1_N", "tension_anchor_1_N", "lambda_1"]
    assert all(c.endswith(("_m", "_s", "_N", "_m_per_s")) or c.startswith("lambda_") or c in ("status", "branch_jump")
               for c in header)
    keys = _keys(d)
    assert not [k for k in keys if any(w in k for w in ("wall", "time", "samples_per", "_ms", "host", "finished"))]
    timings = json.loads((out / "timings.json").read_text())
    assert timings["path"]["samples"] == sm["samples"] and timings["path"]["wall_s"] > 0
    report = (out / "report.md").read_text()
    assert f"| unreachable | {st['start_t_s']:.6g} | {st['end_t_s']:.6g} |" in report
    for name in ("path_lengths.png", "path_rates.png", "path_tensions.png", "path_lambda.png", "path_robot.png"):
        assert (out / name).stat().st_size > 1000 and f"({name})" in report
    # a rerun reproduces every file but timings.json byte for byte
    again = tmp_path / "again"
    assert cli(["path", scenario_files / "csa.yaml", "upback", "--rate", "20", "--out", again, "--quiet"], capsys)[0] == 3
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(p.name for p in again.iterdir()) and "timings.json" in names
    for name in names:
        if name != "timings.json":
            assert (out / name).read_bytes() == (again / name).read_bytes(), name


def _keys(obj) -> set:
    if isinstance(obj, dict):
        return set(obj) | set().union(*(_keys(v) for v in obj.values()))
    if isinstance(obj, list):
        return set().union(*(_keys(v) for v in obj))
    return set()


def test_closed_circle_returns_to_its_first_lengths(csb):
    spec = parse_scenario(CSB_TEXT + PATHS).paths["ring"]
    s = sample_path(spec, 100.0)
    run = solve_path(csb.robot, csb.inverse, s, spec=spec, sag_cost=False)
    assert run.counts["reached"] == len(s)
    np.testing.assert_array_equal(s.position[-1], s.position[0])
    assert np.max(np.abs(run.L0[-1] - run.L0[0])) <= 1e-9
    # the same target gives the same answer, whatever the start
    cold = InverseSolver(csb.robot, csb.inverse).solve(s.position[0], required=False)
    assert np.max(np.abs(cold.raw[2] - run.L0[-1])) <= 1e-9
    assert run.flagged == [] and np.all(run.checked[1:] | run.joined[1:]) and np.all(run.rate[[0, -1]] == 0.0)


def test_rates_match_finite_differences(csb):
    """Exact dL0/dt (inverse.rates.length_rates) along a smooth path against central differences of
    the L0 solution, h = 1e-6 m along the velocity."""
    pytest.importorskip("cdpm_nlp.inverse.rates")
    spec = parse_scenario(CSB_TEXT + PATHS).paths["across"]
    s = sample_path(spec, 10.0)
    run = solve_path(csb.robot, csb.inverse, s, spec=spec, sag_cost=False)
    ik = InverseSolver(csb.robot, csb.inverse)
    h = 1e-6
    for k in range(2, len(s) - 2, 3):
        v = s.velocity[k]
        speed = float(np.linalg.norm(v))
        u = v / speed
        ends = [ik.solve(s.position[k] + sgn * h * u, objective="sum", required=False) for sgn in (1, -1)]
        assert all(e.reached for e in ends)
        fd = (ends[0].raw[2] - ends[1].raw[2]) / (2 * h) * speed
        np.testing.assert_allclose(run.rate[k], fd, rtol=1e-5, atol=1e-5 * np.max(np.abs(fd)))


def _synthetic_run(L0, rate, t):
    k, n = L0.shape
    nan = np.full((k, n), np.nan)
    return PathRun(n=n, position=np.zeros((k, 2)), status=np.array(["reached"] * k, dtype=object), reason=[""] * k,
                   required_lambda=np.full(k, np.nan), L0=L0, H=nan, V=nan, tension_end=nan, tension_anchor=nan,
                   lam=nan, sag_error=None, method=[""] * k, sample_time=np.zeros(k),
                   samples=PathSamples(t, np.zeros((k, 2)), np.zeros((k, 2))), rate=rate)


def test_branch_check_flags_a_jump_but_not_a_kink_or_curvature():
    t = np.arange(201) / 100.0
    L0 = np.column_stack([1 + 0.2 * np.sin(3 * t), 1.5 - 0.1 * t**2, 2 + 0.1 * t])
    r = np.column_stack([0.6 * np.cos(3 * t), -0.2 * t, np.full(t.size, 0.1)])
    # a kink: cable 2's rate jumps at t = 1.005 (a bound becoming active inside a step)
    kink = t > 1.005
    L0[kink, 1] += 0.3 * (t[kink] - 1.005)
    r[kink, 1] += 0.3
    run = _synthetic_run(L0.copy(), r, t)
    _check_branches(run)
    assert run.flagged == [] and run.checked[1:].all()
    jumped = L0.copy()
    jumped[120:, 0] += 2e-3  # the answer moves to another branch between samples 119 and 120 (2 mm)
    jumped[150:, 2] += 3 * JUMP_FLOOR_M  # and, where the rate does not change, by a few micrometres
    run = _synthetic_run(jumped, r, t)
    _check_branches(run)
    assert [(f["sample"], f["cables"]) for f in run.flagged] == [(120, [1]), (150, [3])]
    assert run.branch_jump.tolist() == [int(k in (120, 150)) for k in range(t.size)]
    r2 = r.copy()
    r2[50] = np.nan  # a rate not defined: its two steps are not checked, never flagged
    run = _synthetic_run(L0.copy(), r2, t)
    _check_branches(run)
    assert run.unchecked.tolist() == [50, 51] and run.flagged == []


# ---------------------------------------------------------------------------------------------- CSV paths
def test_a_csv_path_is_solved_at_its_own_times(csb, tmp_path, capsys, monkeypatch):
    f = tmp_path / "wave.csv"
    t = np.linspace(0.0, 1.0, 21)
    f.write_text("t,x,y\n" + "".join(f"{a!r},{1.0 + 0.2 * a!r},{-1.4 + 0.05 * math.sin(3 * a)!r}\n" for a in t.tolist()))
    out = tmp_path / "out"
    code, stdout, err = cli(["path", SCENARIOS / "csb.yaml", f, "--out", out, "--no-sag-cost", "--quiet", "--json"],
                            capsys)
    assert code == 0, err
    d = json.loads(stdout)
    assert d["path"]["source"] == str(f) and d["path"]["samples"] == 21 and d["summary"]["reached"] == 21
    assert "estimated" in d["path"]["velocities"] and d["settings"]["sag_cost"] is False
    header = (out / "path.csv").read_text().splitlines()[0]
    assert "sag_error_m" not in header and header.endswith("status,branch_jump")
    samples = read_path_csv(f)
    np.testing.assert_allclose(samples.velocity[5], (0.2, 0.15 * math.cos(3 * t[5])), atol=1e-3)
    # its default folder is named after the file
    monkeypatch.chdir(tmp_path)
    code, _, err = cli(["path", SCENARIOS / "csb.yaml", f, "--no-sag-cost", "--quiet"], capsys)
    assert code == 0 and (tmp_path / "results" / "csb-path-wave" / "path.csv").exists()


@pytest.mark.parametrize("text, message", [
    ("t,x,y\n0,1,-1\n0.1,1.1,-1\n0.1,1.2,-1\n", "row 3, column t: times must increase"),
    ("t,x,y\n0,1,-1\n0.1,oops,-1\n", "row 2, column x: not a number: 'oops'"),
    ("t,x,y,z\n0,1,-1,0\n", "column 'z': unknown column"),
    ("t,x\n0,1\n", "column 'y': missing from the header"),
    ("t,x,y\n", "no rows after the header"),
])
def test_a_bad_csv_path_is_one_line_naming_row_and_column(tmp_path, capsys, text, message):
    f = tmp_path / "p.csv"
    f.write_text(text)
    code, _, err = cli(["path", SCENARIOS / "csb.yaml", f, "--out", tmp_path / "out"], capsys)
    assert code == 2 and one_line_error(err) and message in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("args, message", [
    (["nowhere"], "PATH: no path named 'nowhere' in the scenario (its paths: upback, ring, across, slow)"),
    (["ring", "--rate", "0"], "--rate: must be > 0"),
    (["ring", "--rate", "1e7"], "--rate: at most 1e6 Hz"),
    (["slow", "--rate", "1e4"], "more than 1,000,000"),
])
def test_bad_path_arguments(scenario_files, tmp_path, capsys, args, message):
    code, _, err = cli(["path", scenario_files / "csb.yaml", *args, "--out", tmp_path / "out"], capsys)
    assert code == 2 and one_line_error(err) and message in err, err
    assert not (tmp_path / "out").exists()


def test_rate_with_a_csv_path_is_refused(tmp_path, capsys):
    f = tmp_path / "p.csv"
    f.write_text("t,x,y\n0,1,-1\n1,1.1,-1\n")
    code, _, err = cli(["path", SCENARIOS / "csb.yaml", f, "--rate", "50"], capsys)
    assert code == 2 and one_line_error(err) and "--rate: a CSV path is solved at its own times" in err


@pytest.mark.parametrize("where", ["existing file", "below a file", "a reproduction"])
def test_bad_out_fails_before_solving_and_writes_nothing(scenario_files, tmp_path, capsys, monkeypatch, where):
    import cdpm_nlp.paths.follow

    monkeypatch.setattr(cdpm_nlp.paths.follow, "solve_path", lambda *a, **k: pytest.fail("solved before checking --out"))
    blocker = tmp_path / "README.md"
    blocker.write_text("keep me\n")
    out = {"existing file": blocker, "below a file": blocker / "sub", "a reproduction": tmp_path / "repro"}[where]
    if where == "a reproduction":
        out.mkdir()
        (out / "run.json").write_text("{}\n")
    code, _, err = cli(["path", scenario_files / "csb.yaml", "ring", "--out", out], capsys)
    assert code == 2 and one_line_error(err) and "--out: " in err
    assert blocker.read_text() == "keep me\n"
    assert sorted(p.name for p in tmp_path.rglob("*")) == sorted(
        ["README.md"] + (["repro", "run.json"] if where == "a reproduction" else []))


def test_ctrl_c_during_a_path_leaves_previous_results_intact(scenario_files, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "path.csv").write_text("previous\n")
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.Popen([sys.executable, "-m", "cdpm_nlp.cli", "path", str(scenario_files / "csa.yaml"), "slow",
                          "--rate", "20", "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=env, start_new_session=True)
    try:
        line = ""
        while "solving" not in line:  # the progress lines on stderr (readline waits for them)
            line = p.stderr.readline()
            assert line or p.poll() is None, "the command ended before solving"
        time.sleep(0.5)
        assert p.poll() is None, "the path finished before it could be interrupted"
        os.killpg(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=HANG_GUARD_S)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130
    assert "interrupted" in err and "Traceback" not in err
    assert (out / "path.csv").read_text() == "previous\n" and sorted(x.name for x in out.iterdir()) == ["path.csv"]


# ---------------------------------------------------------------------------------------------- ik --targets
def test_targets_file_gives_one_row_per_target(tmp_path, capsys):
    f = tmp_path / "t.csv"
    f.write_text("y,x\n-1.0,0.3\n-1.0,0.32\n-0.2,0\n")
    code, out, err = cli(["ik", SCENARIOS / "csa.yaml", "--targets", f, "--quiet"], capsys)
    assert code == 3, err  # one of them is unreachable
    lines = out.splitlines()
    header = lines[0].split(",")
    assert header[:2] == ["x_m", "y_m"] and header[2:6] == ["L0_1_m", "tension_end_1_N", "tension_anchor_1_N",
                                                             "lambda_1"]
    assert header[-3:] == ["sag_error_m", "required_lambda", "status"] and not any(c.startswith(("t_s", "dL0dt")) for c in header)
    rows = [dict(zip(header, r.split(","))) for r in lines[1:]]
    assert [r["status"] for r in rows] == ["reached", "reached", "unreachable"]
    assert (rows[0]["x_m"], rows[0]["y_m"]) == ("0.3", "-1.0") and rows[2]["L0_1_m"] == ""
    single = InverseSolver(*_csa()).solve((0.32, -1.0), required=False)
    assert float(rows[1]["L0_2_m"]) == pytest.approx(single.raw[2][1], abs=1e-9)
    code, out, err = cli(["ik", SCENARIOS / "csa.yaml", "--targets", f, "--out", tmp_path / "o", "--no-sag-cost"],
                         capsys)
    assert code == 3 and "wrote" in out
    text = (tmp_path / "o" / "targets.csv").read_text()
    assert text.splitlines()[0].endswith("lambda_3,required_lambda,status") and len(text.splitlines()) == 4


def _csa():
    sc = parse_scenario(CSA_TEXT)
    return sc.robot, sc.inverse


@pytest.mark.parametrize("text, message", [
    ("x,y\n0.3,-1\n0.5,abc\n", "row 2, column y: not a number: 'abc'"),
    ("x,y\n0.3,-1\n0.5,-1\n0.4,nan\n", "row 3, column y: must be finite"),
    ("x,y\n0.3,-1\n0.5\n", "row 2, column y: missing value"),
    ("x,y\n0.3,-1\n0.5,-1,7\n", "row 2, column 3: 3 values, but the header has 2 columns"),
    ("x,y\n0.3,-1\n\n,-1\n", "row 3, column x: missing value"),
    ("x,y,z\n0.3,-1,0\n", "column 'z': unknown column"),
    ("x\n0.3\n", "column 'y': missing from the header"),
    ("", "empty file"),
])
def test_a_bad_targets_row_names_the_row_and_the_column(tmp_path, capsys, monkeypatch, text, message):
    import cdpm_nlp.paths.follow

    monkeypatch.setattr(cdpm_nlp.paths.follow, "solve_targets", lambda *a, **k: pytest.fail("solved a bad file"))
    f = tmp_path / "t.csv"
    f.write_text(text)
    code, out, err = cli(["ik", SCENARIOS / "csa.yaml", "--targets", f, "--out", tmp_path / "o"], capsys)
    assert code == 2 and one_line_error(err) and message in err and out == "", err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("extra, message", [
    (["--json"], "--json: not with --targets"), (["--plot", "x.png"], "--plot: not with --targets")])
def test_targets_flags_that_do_not_fit(tmp_path, capsys, extra, message):
    f = tmp_path / "t.csv"
    f.write_text("x,y\n0.3,-1\n")
    code, _, err = cli(["ik", SCENARIOS / "csa.yaml", "--targets", f, *extra], capsys)
    assert code == 2 and one_line_error(err) and message in err
    code, _, err = cli(["ik", SCENARIOS / "csa.yaml", "--target", "0.3", "-1", "--out", tmp_path], capsys)
    assert code == 2 and "--out: goes with --targets" in err


def test_path_figures_accept_empty_input(tmp_path, csa):
    from cdpm_nlp import plots

    t = np.empty(0)
    e = np.empty((0, 3))
    plots.path_lengths_figure(t, e, [], tmp_path / "a.png", "empty")
    plots.path_rates_figure(t, e, [], tmp_path / "b.png", "empty")
    plots.path_tensions_figure(t, e, e, [], tmp_path / "c.png", "empty")
    plots.path_lambda_figure(t, e, math.inf, [], tmp_path / "d.png", "empty")
    plots.path_robot_figure(csa.robot, np.empty((0, 2)), np.empty(0, bool), [], tmp_path / "e.png", "empty")
    assert len(list(tmp_path.glob("*.png"))) == 5


def test_the_documented_path_examples_parse():
    """The `paths:` examples of README.md and docs/scenario-schema.md are valid scenario blocks."""
    import re

    from .conftest import ROOT

    blocks = []
    for name in ("README.md", "docs/scenario-schema.md"):
        text = (ROOT / name).read_text(encoding="utf-8")
        blocks += [b for b in re.findall(r"```yaml\n(.*?)```", text, re.S) if b.lstrip().startswith("paths:")]
    assert len(blocks) >= 2
    for b in blocks:
        sc = parse_scenario(CSB_TEXT + "\n" + b)
        assert {"ring", "sweep", "square"} <= set(sc.paths)
        for spec in sc.paths.values():
            assert len(sample_path(spec, 100.0)) > 2
    schema = (ROOT / "docs" / "scenario-schema.md").read_text(encoding="utf-8")
    example = schema.split("## A complete example")[1].split("```yaml\n")[1].split("```")[0]
    assert list(parse_scenario(example).paths) == ["sweep"]


def test_without_rates_every_step_is_rewalked_and_the_rate_columns_empty(csb, monkeypatch):
    """A build without inverse.rates.length_rates (a stand-in returning no rates): no step is checked
    by the rule, each is re-walked in substeps instead (paths.seams: joined, none flagged), the
    dL0dt columns are empty, the rest is solved as usual."""
    import cdpm_nlp.paths.follow as ps
    from cdpm_nlp.reports.path import path_csv

    monkeypatch.setattr(ps, "_length_rates", lambda: None)
    spec = parse_scenario(CSB_TEXT + PATHS).paths["across"]
    run = solve_path(csb.robot, csb.inverse, sample_path(spec, 5.0), spec=spec, sag_cost=False)
    assert run.counts["reached"] == len(run.t) and not run.checked.any() and run.flagged == []
    assert run.joined[1:].all() and run.unchecked.size == 0 and run.jumps == []
    lines = path_csv(run, csb.robot).splitlines()
    j = lines[0].split(",").index("dL0dt_2_m_per_s")
    assert all(r.split(",")[j] == "" for r in lines[1:])


def test_targets_csv_gives_the_required_lambda_of_a_target_not_reached(tmp_path, capsys):
    # at Lambda_max = 1 the first target is reached, the second needs a little more sag: its row says
    # how much, as the one-off IK does
    import csv

    f = tmp_path / "t.csv"
    f.write_text("x,y\n1.0,-0.05\n0.3,-1.0\n")
    code, out, _ = cli(["ik", SCENARIOS / "csa.yaml", "--targets", f, "--lambda-max", "1.0", "--no-sag-cost"],
                       capsys)
    rows = list(csv.DictReader(out.splitlines()))
    one = InverseSolver(*_csa()).solve((0.3, -1.0), lambda_max=1.0)
    assert code == 3 and rows[0]["status"] == "reached" and rows[0]["required_lambda"] == ""
    assert rows[1]["status"] == "unreachable" == str(one.status) and one.required_lambda is not None
    assert float(rows[1]["required_lambda"]) == pytest.approx(one.required_lambda, rel=1e-6)
    assert float(rows[1]["required_lambda"]) > 1.0
