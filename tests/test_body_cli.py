"""Spatial and rigid-platform scenarios through the CLI: JSON contract and bad input."""
from __future__ import annotations

import json

import numpy as np
import pytest

from cdpm_nlp.model.rotations import rotation

from .conftest import cli, one_line_error

RIGID2 = """
name: rigid2
end_effector: {mass: 10.0, center_of_mass: [0.0, -0.05]}
cables:
  - {anchor: [0.0, 3.0], attachment: [-0.2, 0.0], EA: 1.0e5, mass_per_length: 0.05}
  - {anchor: [4.0, 3.0], attachment: [0.2, 0.0], EA: 1.0e5, mass_per_length: 0.05}
"""

CRANE = """
name: crane
end_effector: {mass: 30.0}
cable_defaults: {EA: 1.0e6, mass_per_length: 0.1}
cables:
  - {anchor: [0.0, 0.0, 25.0]}
  - {anchor: [60.0, 0.0, 25.0]}
  - {anchor: [60.0, 50.0, 25.0]}
  - {anchor: [0.0, 50.0, 25.0]}
"""


def _write(tmp_path, text, name="s.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_ik_json_of_a_spatial_rigid_robot(capsys):
    code, out, _ = cli(["ik", "scenarios/cogiro8.yaml", "--target", "0.5", "-0.5", "2.0", "--orientation", "3", "-2",
                        "10", "--json"], capsys)
    assert code == 0
    d = json.loads(out)
    assert d["status"] == "reached" and d["dimension"] == 3 and d["platform"] == "rigid"
    assert d["orientation"] == pytest.approx([3.0, -2.0, 10.0])
    R = np.array(d["rotation_matrix"])
    np.testing.assert_allclose(R, rotation(np.radians([3, -2, 10]), 3), atol=1e-12)
    assert d["verification"]["moment_error"] < 1e-9
    f = np.array([c["force_on_platform"] for c in d["cables"]])
    assert abs(f[:, 2].sum() - d["robot"]["end_effector_mass"] * d["robot"]["gravity"]) < 1e-6
    assert all(c["H"] >= 0 for c in d["cables"])  # in space H is the horizontal tension's magnitude


def test_ik_json_of_an_unreached_rigid_target(capsys):
    """A verdict other than 'reached' prints its JSON too (it raised in the rotation of no angles)."""
    code, out, err = cli(["ik", "scenarios/cogiro8.yaml", "--target", "0", "4", "1", "--json"], capsys)
    assert "Traceback" not in err
    d = json.loads(out)
    assert d["status"] == "unreachable" and code != 0
    assert d["position"] is None and d["orientation"] is None and d["rotation_matrix"] is None
    assert "certificate" in d["proof"]
    assert d["required_lambda"] is None and d["required_lambda_lower_bound"] > d["lambda_max"]


def test_orientation_follows_from_equilibrium_with_two_planar_cables(tmp_path, capsys):
    s = _write(tmp_path, RIGID2)
    code, out, _ = cli(["ik", s, "--target", "2.0", "1.0", "--json"], capsys)
    assert code == 0
    d = json.loads(out)
    assert d["status"] == "reached" and d["free_orientation"]
    assert abs(d["orientation"][0]) < 1e-6  # symmetric robot, centre of mass below: level
    code, out, err = cli(["ik", s, "--target", "2.0", "1.0", "--orientation", "5"], capsys)
    assert code == 2 and one_line_error(err) and "follows from equilibrium" in err


@pytest.mark.parametrize("args,needle", [
    (["ik", "CRANE", "--target", "30", "25"], "--target: expected 3 coordinates"),
    (["ik", "CRANE", "--target", "30", "25", "10", "--orientation", "5"], "point-mass end-effector has no orientation"),
    (["ik", "scenarios/cogiro8.yaml", "--target", "0", "0", "2", "--orientation", "5"], "expected 3 angles"),
    (["ik", "scenarios/cogiro8.yaml", "--target", "0", "0", "2", "--fix", "1=1.01", "2=1.01", "3=1.01"],
     "at most n - DOF = 2"),
    (["ik", "scenarios/csa.yaml", "--target", "0.3", "-1", "--orientation", "5"], "point-mass end-effector has no orientation"),
    (["dk", "scenarios/cogiro8.yaml", "--trial", "0", "0"], "--trial: expected 3 coordinates"),
    (["workspace", "CRANE"], "no workspace block"),
    (["path", "CRANE", "p"], "no path named 'p' in the scenario (its paths: none)"),
    (["workspace", "scenarios/crane4.yaml", "--orientation", "5"], "no orientation"),
])
def test_bad_flags_are_one_line_errors(args, needle, tmp_path, capsys):
    crane = _write(tmp_path, CRANE)
    args = [str(crane) if a == "CRANE" else a for a in args]
    code, out, err = cli(args, capsys)
    assert code == 2 and one_line_error(err) and needle in err, err


@pytest.mark.parametrize("edit,field", [
    (("[60.0, 0.0, 25.0]", "[60.0, 0.0]"), "cable 2.anchor"),
    (("[60.0, 0.0, 25.0]", "[60.0, 0.0, .nan]"), "cable 2.anchor.z"),
    (("[60.0, 0.0, 25.0]", "[60.0, zero, 25.0]"), "cable 2.anchor.y"),
    (("{anchor: [0.0, 50.0, 25.0]}", "{anchor: [0.0, 50.0, 25.0], attachment: [0.1, 0.1]}"), "cable 4.attachment"),
    (("{mass: 30.0}", "{mass: 30.0, center_of_mass: [0.0, 0.0]}"), "end_effector.center_of_mass"),
    (("{mass: 30.0}", "{mass: 30.0, center_of_mass: [0.0, 0.0, 1.0]}"), "end_effector.center_of_mass"),
])
def test_malformed_spatial_scenarios_name_the_field(edit, field, tmp_path, capsys):
    text = CRANE.replace(*edit)
    assert text != CRANE
    s = _write(tmp_path, text)
    code, out, err = cli(["validate", s], capsys)
    assert code == 2 and one_line_error(err) and f"error: {s}: {field}" in err, err


def test_target_orientation_checks_in_scenarios(tmp_path, capsys):
    bad = CRANE + "targets:\n  - {position: [30.0, 25.0, 10.0], orientation: [0.0, 0.0, 5.0]}\n"
    code, _, err = cli(["validate", _write(tmp_path, bad)], capsys)
    assert code == 2 and one_line_error(err) and "target 1.orientation" in err
    bad = RIGID2 + "targets:\n  - {position: [2.0, 1.0], orientation: [5.0]}\n"
    code, _, err = cli(["validate", _write(tmp_path, bad, "r.yaml")], capsys)
    assert code == 2 and one_line_error(err) and "follows from equilibrium" in err


def test_validate_prints_dimension_platform_dof_and_redundancy(capsys):
    code, out, _ = cli(["validate", "scenarios/cogiro8.yaml"], capsys)
    assert code == 0 and "dimension 3" in out and "rigid" in out and "6 DOF" in out and "redundancy 2" in out


def test_dk_start_pose_and_stability_text(capsys):
    code, out, _ = cli(["dk", "scenarios/planar_rigid4.yaml", "--trial", "2.0", "1.5", "--orientation", "3"], capsys)
    assert code == 0 and "theta" in out and "stable" in out


def test_run_and_workspace_of_a_spatial_scenario(tmp_path, capsys):
    s = _write(tmp_path, CRANE + "targets:\n  - [30.0, 25.0, 10.0]\n  - [30.0, 25.0, 30.0]\n"
               "workspace: {x: [20.0, 40.0, 3], y: [20.0, 30.0, 2], z: [5.0, 15.0, 2]}\n")
    code, out, _ = cli(["run", s, "--out", tmp_path / "run", "--quiet"], capsys)
    assert code == 0
    names = {p.name for p in (tmp_path / "run").iterdir()}
    assert {"report.md", "run.json", "targets.csv", "workspace.csv", "configurations.png", "sag_cost.csv",
            "workspace_reachability.png", "workspace_required_lambda.png", "workspace_sag_error.png",
            "workspace_tension_end.png", "workspace_tension_anchor.png", "workspace_length.png"} <= names
    d = json.loads((tmp_path / "run" / "run.json").read_text())
    assert [t["status"] for t in d["targets"]] == ["reached", "unreachable"]
    # what ignoring sag costs: per target (above the anchors no straight-cable answer either) and per grid point
    assert d["sag_cost"][0]["sag_error_m"] > 1e-4 and not d["sag_cost"][0]["reason"]
    assert d["sag_cost"][1]["sag_error_m"] is None and "unreachable" in d["sag_cost"][1]["reason"]
    sag_rows = (tmp_path / "run" / "sag_cost.csv").read_text().splitlines()
    assert sag_rows[0].startswith("target,x_m,y_m,z_m,straight_L0_1_m") and len(sag_rows) == 3
    rows = (tmp_path / "run" / "workspace.csv").read_text().splitlines()
    assert rows[0].startswith("x_m,y_m,z_m,status,required_lambda,lambda_1") and len(rows) == 1 + 12
    assert rows[0].endswith(",sag_error_m") and all(float(r.split(",")[-1]) > 0 for r in rows[1:])
    report = (tmp_path / "run" / "report.md").read_text()
    assert "Slackening" not in report and "crane" in report  # the paper's title belongs to its scenarios only
    code, out, err = cli(["workspace", s, "--out", tmp_path / "ws", "--grid", "20", "40", "3", "20", "30", "2"],
                         capsys)
    assert code == 2 and one_line_error(err) and "expected 9 values" in err and not (tmp_path / "ws").exists()
    code, out, _ = cli(["workspace", s, "--out", tmp_path / "ws", "--grid", "20", "40", "2", "25", "25", "1",
                        "10", "10", "1", "--quiet"], capsys)
    rows = (tmp_path / "ws" / "workspace.csv").read_text().splitlines()
    assert code == 0 and len(rows) == 3 and "sag_error_m" not in rows[0]
    assert not (tmp_path / "ws" / "workspace_sag_error.png").exists()
    code, out, _ = cli(["workspace", s, "--out", tmp_path / "ws2", "--grid", "20", "40", "2", "25", "25", "1",
                        "10", "10", "1", "--sag-cost", "--quiet"], capsys)
    rows = (tmp_path / "ws2" / "workspace.csv").read_text().splitlines()
    assert code == 0 and rows[0].endswith(",sag_error_m") and (tmp_path / "ws2" / "workspace_sag_error.png").exists()


def test_plot_and_csv_of_one_body_solution(tmp_path, capsys):
    png, csv = tmp_path / "c.png", tmp_path / "c.csv"
    code, out, _ = cli(["ik", "scenarios/cogiro8.yaml", "--target", "1", "-1", "2", "--orientation", "0", "0", "15",
                        "--plot", png, "--csv", csv, "--json"], capsys)
    assert code == 0 and png.stat().st_size > 1000
    rows = csv.read_text().splitlines()
    assert rows[0].startswith("cable,anchor_x_m,anchor_y_m,anchor_z_m,attachment_x_m") and len(rows) == 9
    d = json.loads(out)
    L0 = [float(r.split(",")[rows[0].split(",").index("L0_m")]) for r in rows[1:]]
    assert L0 == [c["L0"] for c in d["cables"]]
    code, _, err = cli(["dk", "scenarios/planar_rigid4.yaml", "--trial", "2", "1.5", "--plot", tmp_path / "d.jpg"],
                       capsys)
    assert code == 2 and one_line_error(err) and "PNG" in err


def test_many_targets_of_a_body_robot(tmp_path, capsys):
    f = tmp_path / "t.csv"
    f.write_text("x,y,z,roll_deg,pitch_deg,yaw_deg\n0,0,2,0,0,10\n1,-1,1.5,2,0,0\n")
    code, out, _ = cli(["ik", "scenarios/cogiro8.yaml", "--targets", f], capsys)
    rows = out.splitlines()
    # one row per target, the planar point mass's columns with the orientation after the position
    assert code == 0 and rows[0].startswith("x_m,y_m,z_m,roll_deg,pitch_deg,yaw_deg,L0_1_m") and len(rows) == 1 + 2
    assert float(rows[1].split(",")[5]) == pytest.approx(10.0, abs=1e-9) and rows[1].endswith(",reached")
    g = tmp_path / "c.csv"
    g.write_text("y,x,z\n25,30,10\n25,30,30\n")  # any column order; the second target is above the anchors
    code, out, _ = cli(["ik", "scenarios/crane4.yaml", "--targets", g, "--out", tmp_path / "o"], capsys)
    assert code == 3 and out == f"crane4: 2 targets: 1 reached, 1 unreachable, 0 failed; wrote {tmp_path / 'o' / 'targets.csv'}\n"
    rows = (tmp_path / "o" / "targets.csv").read_text().splitlines()
    assert rows[-1].endswith(",unreachable") and rows[1].split(",")[0:3] == ["30.0", "25.0", "10.0"]
    assert rows[0].endswith(",sag_error_m,required_lambda,status") and float(rows[1].split(",")[-3]) > 1e-4
    assert rows[-1].split(",")[-3] == ""  # no sag error where the target is not reached
    code, out, _ = cli(["ik", "scenarios/crane4.yaml", "--targets", g, "--no-sag-cost"], capsys)
    assert code == 3 and "sag_error_m" not in out.splitlines()[0]
    code, _, err = cli(["ik", "scenarios/crane4.yaml", "--targets", f], capsys)  # roll_deg for a point mass
    assert code == 2 and one_line_error(err) and "unknown column" in err
