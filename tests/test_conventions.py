"""One set of output conventions for every kind of robot, and messages that say what to change
(issue 23, items 7, 9 and 11): angles wrapped to (-180, 180], an unstable DK answer that says so
and points to --start, units in every CSV header, the same summaries and descriptions for every
kind, the tool's own CSV outputs readable back as input, errors that name the file and the field
at fault, warnings for physically implausible DK answers, and a hint with a failed IK verdict."""
from __future__ import annotations

import csv
import json
import math
import re
from dataclasses import replace

import numpy as np
import pytest

from cdpm_nlp import ScenarioError, load_scenario, parse_scenario
from cdpm_nlp.model.rotations import rotation

from .conftest import SCENARIOS, cli, one_line_error
from .test_body_cli import RIGID2  # the 2-cable rigid platform of the body CLI tests

COGIRO = SCENARIOS / "cogiro8.yaml"
CRANE = SCENARIOS / "crane4.yaml"
CSA = SCENARIOS / "csa.yaml"
CSB = SCENARIOS / "csb.yaml"
RIGID4 = SCENARIOS / "planar_rigid4.yaml"


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _angles_in_range(values) -> bool:
    return all(-180.0 < v <= 180.0 for v in values)


# ------------------------------------------------------------------------------ 7. angles, DK stability
def test_reported_angles_are_wrapped_and_mean_the_same_rotation():
    from cdpm_nlp.model.rotations import wrapped_degrees
    from cdpm_nlp.direct.result import pose_dict

    sc = load_scenario(COGIRO)
    raw = np.radians([-583.776744, -49.308587, 1610.54341])
    d = pose_dict(sc.robot, np.zeros(3), raw)
    assert _angles_in_range(d["orientation"])
    np.testing.assert_allclose(rotation(np.radians(d["orientation"]), 3), rotation(raw, 3), atol=1e-12)
    # values already in range are reported exactly as they are; 180 stays 180, -180 becomes 180
    assert wrapped_degrees(np.radians([10.0, 0.1, -179.5])) == [math.degrees(math.radians(v)) for v in (10, 0.1, -179.5)]
    assert wrapped_degrees([math.pi, -math.pi]) == [180.0, 180.0]


def test_path_angles_stay_continuous_and_start_within_one_turn():
    from cdpm_nlp.model.rotations import path_degrees

    # yaw passes 180 deg along the path: no jump of 360; a path starting at 370 deg is shifted a turn
    yaw = np.radians([170.0, 179.0, -172.0, np.nan, -160.0])
    d = path_degrees(yaw[:, None])[:, 0]
    np.testing.assert_allclose(d[[0, 1, 2, 4]], [170.0, 179.0, 188.0, 200.0], atol=1e-9)
    assert np.isnan(d[3])
    d = path_degrees(np.radians([[370.0], [380.0]]))[:, 0]
    np.testing.assert_allclose(d, [10.0, 20.0], atol=1e-9)
    assert np.all(np.abs(np.diff(d)) < 180)


def test_dk_answer_without_start_is_wrapped_and_an_unstable_one_says_so(capsys):
    code, out, _ = cli(["ik", COGIRO, "--target", 0, 0, 2, "--orientation", 0, 0, 10, "--json"], capsys)
    assert code == 0
    lengths = [f"{c['L0']:.6g}" for c in json.loads(out)["cables"]]
    code, out, err = cli(["dk", COGIRO, "--lengths", *lengths, "--json"], capsys)
    d = json.loads(out)
    assert code == 0 and d["status"] == "solved"
    assert _angles_in_range(d["orientation"])
    code, text, _ = cli(["dk", COGIRO, "--lengths", *lengths], capsys)
    angles = [float(v) for v in re.findall(r"(?:roll|pitch|yaw) = ([-+0-9.e]+)", text.splitlines()[0])]
    assert len(angles) == 3 and _angles_in_range(angles)
    if d["stable"]:
        assert d["hint"] is None and "NOT stable" not in text
    else:  # the case of the issue (found so here): say so and point to --start
        assert "--start X Y Z ROLL PITCH YAW" in d["hint"]
        assert "NOT stable: an unstable equilibrium" in text.splitlines()[0] and "--start" in text.splitlines()[0]


def test_dk_unstable_answer_points_to_start_for_every_kind(capsys, monkeypatch):
    from cdpm_nlp.direct.pose import BodyDirect

    solve = BodyDirect.solve
    monkeypatch.setattr(BodyDirect, "solve", lambda self, *a, **k: replace(solve(self, *a, **k), stable=False))
    for scenario, trial, names in ((RIGID4, ["2", "1.5"], "X Y THETA"), (CRANE, ["30", "25", "12"], "X Y Z")):
        code, out, _ = cli(["dk", scenario, "--trial", *trial], capsys)
        assert code == 0 and f"NOT stable: an unstable equilibrium" in out and f"--start {names} near" in out
        code, out, _ = cli(["dk", scenario, "--trial", *trial, "--json"], capsys)
        assert f"--start {names}" in json.loads(out)["hint"]


# ------------------------------------------------------------------------------ 9. one set of conventions
UNIT = re.compile(r"^(?:.+_(?:m|N|s|deg|m_per_s)|status|required_lambda|lambda_\d+|lambda|target|cable|reason|"
                  r"branch_jump)$")


def test_planar_workspace_csv_headers_carry_units(tmp_path, capsys):
    code, _, _ = cli(["workspace", CSA, "--grid", "0", "2", "2", "-2", "-0.4", "2", "--jobs", "1", "--quiet",
                      "--out", tmp_path / "w"], capsys)
    assert code == 0
    for name in ("workspace.csv", "workspace_boundary.csv"):
        head = (tmp_path / "w" / name).read_text().splitlines()[0].split(",")
        assert all(UNIT.match(c) for c in head), (name, head)
    head = (tmp_path / "w" / "workspace.csv").read_text().splitlines()[0].split(",")
    # the names the spatial and rigid-platform workspace.csv use (reports.workspace.workspace_csv)
    assert head[:2] == ["x_m", "y_m"]
    assert {"lambda_1", "tension_end_1_N", "tension_anchor_1_N", "L0_1_m", "length_1_m"} <= set(head)


def test_ik_targets_summary_is_the_same_for_every_kind(tmp_path, capsys):
    planar = tmp_path / "p.csv"
    planar.write_text("x,y\n0.5,-1.2125\n")
    spatial = tmp_path / "s.csv"
    spatial.write_text("x,y,z\n30,25,10\n100,25,10\n")  # the second outside the towers: unreachable
    for scenario, targets, want, exit_code in ((CSB, planar, "1 targets: 1 reached, 0 unreachable, 0 failed", 0),
                                               (CRANE, spatial, "2 targets: 1 reached, 1 unreachable, 0 failed", 3)):
        out_dir = tmp_path / scenario.stem
        code, out, _ = cli(["ik", scenario, "--targets", targets, "--out", out_dir, "--no-sag-cost"], capsys)
        assert code == exit_code and f": {want}; wrote " in out, out
        code, out, err = cli(["ik", scenario, "--targets", targets, "--no-sag-cost"], capsys)
        assert code == exit_code and want in err and out.startswith("x_m,y_m,")  # one format for every kind
        assert out.splitlines()[0].endswith(",status")


def test_validate_describes_every_kind_alike(capsys):
    pattern = re.compile(r": ok \([^:]+: (planar|spatial) (point mass|rigid platform), dimension [23], \d+ cables, "
                         r"\d DOF, (redundancy \d+|orientation from equilibrium)")
    for path in sorted(SCENARIOS.glob("*.yaml")):
        code, out, _ = cli(["validate", path], capsys)
        sc = load_scenario(path)
        assert code == 0 and pattern.search(out), out
        if sc.paths:
            assert f", {len(sc.paths)} path" in out, out


def test_the_tools_own_path_csv_reads_back_as_a_path(tmp_path, capsys):
    src = tmp_path / "in.csv"
    src.write_text("t,x,y\n0,0.5,-1.2\n0.1,0.52,-1.2\n0.2,0.54,-1.21\n")
    assert cli(["path", CSB, src, "--out", tmp_path / "a", "--quiet", "--no-sag-cost"], capsys)[0] == 0
    first = _rows(tmp_path / "a" / "path.csv")
    assert list(first[0])[:3] == ["t_s", "x_m", "y_m"]
    assert cli(["path", CSB, tmp_path / "a" / "path.csv", "--out", tmp_path / "b", "--quiet", "--no-sag-cost"],
               capsys)[0] == 0
    again = _rows(tmp_path / "b" / "path.csv")
    for a, b in zip(first, again, strict=True):
        assert [float(a[k]) for k in ("t_s", "x_m", "y_m")] == [float(b[k]) for k in ("t_s", "x_m", "y_m")]
        assert float(a["L0_1_m"]) == pytest.approx(float(b["L0_1_m"]), abs=1e-9)


def test_a_rigid_platforms_path_csv_reads_back_with_its_orientation(tmp_path, capsys):
    src = tmp_path / "in.csv"
    # the last sample outside the frame: not reached, its row keeps the commanded orientation
    src.write_text("t,x,y,theta_deg\n0,2.0,1.5,0\n0.1,2.01,1.5,1\n0.2,2.02,1.5,2\n0.3,5.0,1.5,3\n")
    assert cli(["path", RIGID4, src, "--out", tmp_path / "a", "--quiet", "--no-sag-cost"], capsys)[0] == 3
    first = _rows(tmp_path / "a" / "path.csv")
    assert first[-1]["status"] == "unreachable" and float(first[-1]["theta_deg"]) == pytest.approx(3.0, abs=1e-12)
    assert cli(["path", RIGID4, tmp_path / "a" / "path.csv", "--out", tmp_path / "b", "--quiet", "--no-sag-cost"],
               capsys)[0] == 3
    again = _rows(tmp_path / "b" / "path.csv")
    cols = ("t_s", "x_m", "y_m", "theta_deg")
    for a, b in zip(first, again, strict=True):
        assert [float(a[k]) for k in cols] == pytest.approx([float(b[k]) for k in cols], abs=1e-12)


def test_the_tools_own_targets_csv_reads_back_as_targets(tmp_path, capsys):
    src = tmp_path / "t.csv"
    src.write_text("x_m,y_m,z_m\n30,25,10\n15,12,15\n")  # the output's unit-suffixed names as input
    code, _, _ = cli(["ik", CRANE, "--targets", src, "--out", tmp_path / "a", "--no-sag-cost", "--quiet"], capsys)
    assert code == 0
    code, out, _ = cli(["ik", CRANE, "--targets", tmp_path / "a" / "targets.csv", "--out", tmp_path / "b",
                        "--no-sag-cost"], capsys)
    assert code == 0 and "2 targets: 2 reached" in out  # one target per target, not per cable row
    key = lambda r: (r["x_m"], r["y_m"], r["z_m"], r["L0_1_m"][:12])  # noqa: E731
    assert [key(r) for r in _rows(tmp_path / "a" / "targets.csv")] == [key(r) for r in _rows(tmp_path / "b" /
                                                                                              "targets.csv")]
    planar = tmp_path / "p.csv"
    planar.write_text("x,y\n0.5,-1.2125\n0.25,-0.975\n")
    assert cli(["ik", CSB, "--targets", planar, "--out", tmp_path / "c", "--no-sag-cost", "--quiet"], capsys)[0] == 0
    code, out, _ = cli(["ik", CSB, "--targets", tmp_path / "c" / "targets.csv", "--no-sag-cost"], capsys)
    assert code == 0 and [r["x_m"] for r in csv.DictReader(out.splitlines())] == ["0.5", "0.25"]


def test_unknown_and_doubled_columns_are_still_refused(tmp_path, capsys):
    for text, want in (("x,y,q\n0.5,-1.2\n", "column 'q': unknown column"),
                       ("x,x_m,y\n0.5,0.5,-1.2\n", "column 'x': given twice in the header (as 'x' and 'x_m')")):
        f = tmp_path / "t.csv"
        f.write_text(text)
        code, _, err = cli(["ik", CSB, "--targets", f], capsys)
        assert code == 2 and one_line_error(err) and want in err, err


def test_ik_json_fields_are_named_alike_for_every_kind(capsys):
    _, planar, _ = cli(["ik", CSB, "--target", "0.5", "-1.2125", "--json"], capsys)
    _, spatial, _ = cli(["ik", CRANE, "--target", "30", "25", "10", "--json"], capsys)
    p, s = json.loads(planar), json.loads(spatial)
    assert (p["dimension"], p["platform"], s["dimension"], s["platform"]) == (2, "point", 3, "point")
    shared = {"status", "target", "lambda_max", "objective", "required_lambda", "required_lambda_lower_bound",
              "position", "stable", "cables", "verification", "active_bounds", "reason", "dimension", "platform"}
    assert shared <= set(p) and shared <= set(s)
    _, planar, _ = cli(["dk", CSA, "--trial", "0.3", "-1.0", "--json"], capsys)
    assert {"dimension", "platform", "warnings"} <= set(json.loads(planar))


# ------------------------------------------------------------------------------ 11. messages
def test_scenario_errors_start_with_the_files_name(tmp_path, capsys):
    p = tmp_path / "x.yaml"
    p.write_text(CSA.read_text().replace("{anchor: [1.0, 0.0]}", "{anchor: [1.0, 0.0], EA: -1}"))
    with pytest.raises(ScenarioError) as ei:
        load_scenario(p)
    assert str(ei.value) == f"{p}: cable 2.EA: must be > 0, got -1" and ei.value.field == "cable 2.EA"
    code, _, err = cli(["validate", p], capsys)
    assert code == 2 and one_line_error(err) and err.startswith(f"cdpm-nlp: error: {p}: cable 2.EA: ")


@pytest.mark.parametrize("path, old, new, field, kind", [
    (COGIRO, "anchor: [-7.1775, -5.4361, 5.3911]", "anchor: [-7.1775, -5.4361]", "cable 1.anchor", "spatial"),
    (CRANE, "anchor: [0.0, 0.0, 28.0]", "anchor: [0.0, 0.0]", "cable 1.anchor", "spatial"),
    (COGIRO, "attachment: [0.5032, -0.4928, 0.0]", "attachment: [0.5032, -0.4928]", "cable 1.attachment", "spatial"),
    (RIGID4, "attachment: [0.2, 0.1]", "attachment: [0.2, 0.1, 0.0]", "cable 2.attachment", "planar"),
])
def test_a_point_of_the_wrong_dimension_is_blamed_with_where_the_dimension_comes_from(path, old, new, field, kind):
    text = path.read_text()
    assert old in text
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(text.replace(old, new, 1))
    assert ei.value.field == field, str(ei.value)
    assert f"the robot is taken as {kind} from its anchors" in ei.value.reason


def test_a_number_with_a_unit_is_echoed_and_a_bare_exponent_is_a_number():
    text = CSA.read_text()
    assert "mass: 5.326e-2}" in text
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(text.replace("mass: 5.326e-2}", "mass: 5.326e-2 kg}"))
    assert ei.value.field == "end_effector.mass"
    assert "got the string '5.326e-2 kg'" in ei.value.reason and "write 5.326e-2" in ei.value.reason
    assert parse_scenario(text).robot.mass == 0.05326  # YAML 1.1 would make it a string
    with pytest.raises(ScenarioError) as ei:
        parse_scenario(text.replace("mass: 5.326e-2}", "mass: '0.05'}"))
    assert "got the string '0.05'" in ei.value.reason and "without quotes" in ei.value.reason


def test_a_wrong_orientation_column_lists_the_accepted_ones(tmp_path, capsys):
    f = tmp_path / "t.csv"
    f.write_text("x,y,z,theta_deg\n0,0,2,3\n")
    code, _, err = cli(["ik", COGIRO, "--targets", f], capsys)
    assert code == 2 and one_line_error(err) and err.startswith(f"cdpm-nlp: error: {f}: column 'theta_deg'")
    assert all(name in err for name in ("roll_deg", "pitch_deg", "yaw_deg", "x_m"))


def test_dk_warns_of_implausible_strain_and_tension(capsys):
    code, out, err = cli(["dk", CSA, "--lengths", "0.1", "0.1", "0.1", "--json"], capsys)
    d = json.loads(out)
    EA = load_scenario(CSA).robot.EA
    strain = [max(c["tension_end"], c["tension_anchor"]) / ea for c, ea in zip(d["cables"], EA)]
    over = [i for i, s in enumerate(strain, 1) if s > 0.01]  # inverse.max_strain's default, 1 %
    assert code == 0 and d["status"] == "solved" and over  # the case: 900 % strain, 5,655 N
    assert len(d["warnings"]) == len(over)
    assert all(w.startswith(f"cable {i} pulls ") and "strain" in w for i, w in zip(over, d["warnings"]))
    assert err.count("\n") == 1 and err.startswith("cdpm-nlp: warning: cable 1 pulls 5654.9 N: strain 900 %")
    code, out, err = cli(["dk", CSA, "--lengths", "1.05", "1.23", "1.99", "--json"], capsys)
    assert code == 0 and json.loads(out)["warnings"] == [] and err == ""
    # a rigid platform held from above and below: lengths 2 % shorter than the chords stretch every
    # cable beyond 1 % and above its 600 N cap
    code, out, err = cli(["dk", RIGID4, "--trial", "2", "1.5", "--lambda0", "0.98", "--json"], capsys)
    d = json.loads(out)
    tops = [max(c["tension_end"], c["tension_anchor"]) for c in d["cables"]]
    EA = load_scenario(RIGID4).robot.EA
    assert code == 0 and all(t > 600 and t / ea > 0.01 for t, ea in zip(tops, EA))
    assert len(d["warnings"]) == 4 and all("strain" in w and "above its max_tension 600 N" in w for w in d["warnings"])
    assert err.startswith("cdpm-nlp: warning: ") and err.count("\n") == 1


FLOOR = "max_tension: 600.0}"


def test_a_failed_ik_verdict_says_which_bounds_leave_no_room():
    from cdpm_nlp.inverse.pose import BodyInverse

    # floors of 485 N on every cable with caps of 600 N: the straight-cable certificate does not
    # exclude the pose, and no start finds lengths that close the cables within both
    text = RIGID4.read_text()
    assert FLOOR in text
    sc = parse_scenario(text.replace(FLOOR, "max_tension: 600.0, min_tension: 485.0}"))
    res = BodyInverse(sc.robot, sc.inverse).solve(np.array([2.0, 1.5]))
    if res.status.value != "failed":
        pytest.skip(f"the case is no longer a failed verdict ({res.status.value}): find another")
    assert "closest:" in res.reason and "min_tension 485 N" in res.reason and "max_tension 600 N" in res.reason
    m = re.search(r"leaves a cable end ([0-9.e+-]+) m off the platform", res.reason)
    assert m and float(m.group(1)) > 1e-6  # a real gap, far above the 1e-9 m verification tolerance


def test_a_near_miss_of_a_verified_equilibrium_names_the_bound_and_the_shortfall():
    from cdpm_nlp.inverse.pose import BodyInverse

    sc = load_scenario(RIGID4)
    solver = BodyInverse(sc.robot, sc.inverse)
    res = solver.solve(np.array([2.0, 1.5]))
    assert res.reached
    lam = np.array([c.aspect_ratio for c in res.cables])
    cand = {"h": np.array([c.h for c in res.cables]), "V": np.array([c.V for c in res.cables]),
            "L0": np.array([c.L0 for c in res.cables]), "lam": lam}
    tight = float(lam.max()) / 1.001  # a sag bound this verified equilibrium misses by 0.1 %
    solver.answers._missed(cand, tight)
    hint = solver.answers.hint(tight)
    i = int(np.argmax(lam)) + 1
    assert f"cable {i}'s Lambda" in hint and "above Lambda_max" in hint and "short by 0.1 %" in hint




def test_the_solvers_angles_in_its_own_output_are_skipped_where_orientation_follows_from_equilibrium(tmp_path):
    from cdpm_nlp.cli.poses import path_csv as _path_csv
    from cdpm_nlp.errors import UsageError

    robot = parse_scenario(RIGID2).robot
    assert robot.rigid and robot.orientation_from_equilibrium
    own = tmp_path / "path.csv"
    own.write_text("t_s,x_m,y_m,theta_deg,L0_1_m,status\n0,2.0,1.0,0.5,3.1,reached\n0.1,2.1,1.0,0.7,3.2,reached\n")
    samples, angles = _path_csv(own, robot)
    assert angles is None and samples.position.tolist() == [[2.0, 1.0], [2.1, 1.0]]
    given = tmp_path / "mine.csv"
    given.write_text("t,x,y,theta_deg\n0,2.0,1.0,0.5\n")
    with pytest.raises(UsageError, match="follows from equilibrium"):
        _path_csv(given, robot)


def test_workspace_and_targets_csv_have_the_same_columns_for_every_kind(tmp_path, capsys):
    # one CSV convention: the position (and a rigid platform's angles), then per cable the same
    # names, then the sag error and the status, whatever the kind
    def cable_columns(head):
        return [c for c in head if re.search(r"_\d+(_|$)", c)]

    heads = {}
    for name, scenario, grid in (("planar", CSB, ["0.5", "1.5", "2", "-1.5", "-0.5", "2"]),
                                 ("spatial", CRANE, ["20", "40", "2", "20", "30", "2", "5", "10", "2"])):
        code, _, _ = cli(["workspace", scenario, "--grid", *grid, "--jobs", "1", "--quiet", "--out", tmp_path / name],
                         capsys)
        assert code == 0
        heads[name] = (tmp_path / name / "workspace.csv").read_text().splitlines()[0].split(",")
    n = {"planar": 4, "spatial": 4}
    assert cable_columns(heads["planar"]) == cable_columns(heads["spatial"])
    assert all(f"length_{i}_m" in heads["spatial"] for i in range(1, n["spatial"] + 1))
    t2, t3 = tmp_path / "t2.csv", tmp_path / "t3.csv"
    t2.write_text("x,y\n1.0,-1.2\n")
    t3.write_text("x,y,z\n30,25,10\n")
    out2 = cli(["ik", CSB, "--targets", t2], capsys)[1].splitlines()[0].split(",")
    out3 = cli(["ik", CRANE, "--targets", t3], capsys)[1].splitlines()[0].split(",")
    assert out2[:2] == ["x_m", "y_m"] and out3[:3] == ["x_m", "y_m", "z_m"]
    assert out2[2:] == out3[3:] and out3[-3:] == ["sag_error_m", "required_lambda", "status"]
