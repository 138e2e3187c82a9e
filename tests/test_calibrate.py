"""Calibration (issue 26): the truth of a perturbed robot recovered within its reported uncertainty
for every robot kind, an unidentifiable set of parameters reported as such, outliers given weight 0,
the measurements file, the length offsets and the command."""
from dataclasses import replace

import numpy as np
import pytest

from cdpm_nlp import load_scenario
from cdpm_nlp.calibrate import Measurements, calibrate, read_measurements
from cdpm_nlp.calibrate.fit import Objective
from cdpm_nlp.calibrate.parameters import ParameterSet
from cdpm_nlp.calibrate.problem import PoseModel
from cdpm_nlp.calibrate.synthetic import Perturbation, measure, perturbed, spread_poses
from cdpm_nlp.errors import UsageError

from .conftest import SCENARIOS, cli, one_line_error

PLANAR = SCENARIOS / "calib_planar4.yaml"
TRUTH = Perturbation(anchor=4e-3, offset=4e-3, mass_per_length_rel=0.2, EA_rel=-0.2, attachment=2e-3,
                     center_of_mass=5e-3, seed=3)


def _truth_values(truth, res):
    ps = ParameterSet(truth, tuple(dict.fromkeys(res.groups)))
    return ps.reported(ps.theta0)[0], ps.log


def _z(res, truth):
    """Each estimate's error in its reported standard errors (a positive quantity's in log terms)."""
    true, log = _truth_values(truth, res)
    z = (res.estimate - true) / res.se
    z[log] = np.log(res.estimate[log] / true[log]) / (res.se[log] / res.estimate[log])
    return z


@pytest.fixture(scope="module")
def planar():
    sc = load_scenario(PLANAR)
    truth = perturbed(sc.robot, TRUTH)
    meas, pos, _ = measure(sc, truth, spread_poses(sc, (8, 5), seed=1), sigma_position=1e-4, seed=2,
                           objectives=("sum", "tension"), tensions="anchor", sigma_tension=0.2)
    return sc, truth, meas, pos


def _positions_only(meas):
    return replace(meas, tensions=None)


def test_planar_point_mass_truth_within_its_standard_errors(planar):
    sc, truth, meas, _ = planar
    res = calibrate(sc, _positions_only(meas))
    z = _z(res, truth)
    assert res.identifiable and res.stats.rank == len(res.names)
    assert np.all(np.abs(z) < 3.5), dict(zip(res.names, z.round(2)))
    assert np.max(res.residuals.position_after) < 0.1 * np.max(res.residuals.position_before)
    assert 0.5 < res.stats.scale < 2.0  # the noise as generated
    assert res.verification_error < 1e-9 and not res.rejected_rows


def test_sensitivities_are_the_derivatives_of_the_predictions(planar):
    sc, _, meas, _ = planar
    r = sc.robot
    ps = ParameterSet(r)
    m = PoseModel(r, meas.lengths[:4])
    X0 = m.initial(r, meas.position[:4], None)
    y = np.hstack([meas.position[:4], np.full((4, 2 * r.n), np.nan)])
    obj = Objective(m, ps, y, np.array([1e-4, 1e-4] + [1.0] * 2 * r.n), slice(2, 2), X0)
    res, _ = obj.evaluate(ps.theta0)
    for j in range(ps.size):
        e = np.zeros(ps.size)
        e[j] = 1e-6
        fd = (obj.evaluate(ps.theta0 + e)[0].r - obj.evaluate(ps.theta0 - e)[0].r) / 2e-6
        ok = np.isfinite(fd)
        assert np.allclose(fd[ok], res.J[:, :, j][ok], rtol=1e-4, atol=1e-6 * np.abs(res.J[:, :, j][ok]).max())


def test_mass_cable_weight_and_EA_unidentifiable_from_positions_alone(planar):
    sc, truth, meas, _ = planar
    groups = ("anchors", "length_offset", "mass_per_length", "EA", "mass")
    res = calibrate(sc, _positions_only(meas), groups)
    assert not res.identifiable and res.stats.rank == len(res.names) - 1
    names = {res.names[j] for c in res.stats.unidentified for j in c}
    assert {"mass", "mass_per_length", "EA"} <= names
    for n in ("mass", "mass_per_length", "EA"):
        assert np.isnan(res.se[res.names.index(n)])  # no number pretending to be an estimate's precision
    assert any("measure tensions" in a for a in res.advice)
    # what positions do determine: the ratio of the cables' weight to the platform's
    est = dict(zip(res.names, res.estimate))
    true = dict(zip(res.names, _truth_values(truth, res)[0]))
    ratio = lambda d: d["mass_per_length"] / d["mass"]  # noqa: E731
    assert ratio(est) == pytest.approx(ratio(true), rel=0.05)
    # with the load cells' tensions the same set is determined, and the truth recovered
    full = calibrate(sc, meas, groups, sigma_tension=0.2)
    assert full.identifiable
    z = _z(full, truth)
    assert np.all(np.abs(z) < 3.5), dict(zip(full.names, z.round(2)))


def test_outlying_poses_get_weight_zero_and_do_not_bias_the_fit(planar):
    sc, truth, meas, _ = planar
    bad = meas.position.copy()
    bad[3] += [4e-3, -3e-3]
    bad[11] += [0.0, 6e-3]
    res = calibrate(sc, replace(_positions_only(meas), position=bad))
    assert res.rejected_rows == (meas.rows[3], meas.rows[11])
    assert any("weight 0" in a for a in res.advice)
    assert np.all(np.abs(_z(res, truth)) < 3.5)
    plain = calibrate(sc, replace(_positions_only(meas), position=bad), robust=False)
    good = np.ones(meas.count, bool)
    good[[3, 11]] = False  # without the rejection the outliers pull the fit away from the good poses
    assert not plain.rejected_rows
    assert np.max(plain.residuals.position_after[good]) > 1.5 * np.max(res.residuals.position_after[good])


@pytest.mark.parametrize("name, groups, shape, angles", [
    ("planar_rigid4.yaml", ("anchors", "attachments", "center_of_mass", "length_offset"), (4, 4), 0.01),
    ("crane4.yaml", ("anchors", "mass_per_length", "length_offset"), (3, 3, 2), 0.0),
    ("cogiro8.yaml", ("anchors", "length_offset"), (3, 2, 2), 0.01),
])
def test_every_robot_kind_recovers_its_truth(name, groups, shape, angles):
    sc = load_scenario(SCENARIOS / name)
    # the truth differs in the estimated parameters only (another error would be a model error)
    g = set(groups)
    truth = perturbed(sc.robot, replace(TRUTH, mass_per_length_rel=0.2 * ("mass_per_length" in g),
                                        EA_rel=-0.2 * ("EA" in g), attachment=2e-3 * ("attachments" in g),
                                        center_of_mass=5e-3 * ("center_of_mass" in g)))
    meas, pos, _ = measure(sc, truth, spread_poses(sc, shape, seed=4, angle_deg=4.0), sigma_position=1e-4,
                           sigma_angle_deg=angles, seed=5)
    res = calibrate(sc, meas, groups, sigma_angle_deg=angles or 0.01)
    assert res.identifiable, res.advice
    assert 0.5 < res.stats.scale < 2.0
    z = _z(res, truth)
    assert np.all(np.abs(z) < 3.5), dict(zip(res.names, z.round(2)))
    assert res.verification_error < 1e-6 * sc.robot.span
    assert type(res.robot) is type(sc.robot)


def test_suggested_poses_raise_the_information(planar):
    sc, _, meas, _ = planar
    res = calibrate(sc, _positions_only(meas).subset(slice(0, 16)), suggest=3)
    gains = [s["log_det_gain"] for s in res.suggestions]
    assert len(gains) == 3 and all(g > 0 for g in gains)
    assert gains == sorted(gains, reverse=True)  # greedy D-optimal: log det is submodular
    after = res.extra["se_after_suggestions"]
    assert np.all(after <= res.se * (1 + 1e-9))


def test_measurements_file_round_trip_and_one_line_errors(tmp_path, planar):
    sc, _, meas, _ = planar
    f = tmp_path / "m.csv"
    f.write_text(meas.to_csv())
    back = read_measurements(f, sc.robot)
    assert np.array_equal(back.lengths, meas.lengths) and np.array_equal(back.position, meas.position)
    assert np.array_equal(np.isnan(back.tensions), np.isnan(meas.tensions))
    cases = {
        "L0_1_m,L0_2_m,L0_3_m,x_m,y_m\n1,1,1,0,0\n": "column 'L0_4_m': missing",
        "L0_1_m,L0_2_m,L0_3_m,L0_4_m,x_m,y_m\n1,1,1,1,0,0\n1,1,abc,1,0,0\n": "row 2, column L0_3_m: not a number",
        "L0_1_m,L0_2_m,L0_3_m,L0_4_m,x_m,y_m\n1,1,1,-1,0,0\n": "row 1, column L0_4_m: must be > 0",
        "L0_1_m,L0_2_m,L0_3_m,L0_4_m,x_m,y_m,tension_1_N\n1,1,1,1,0,0,3\n": "name the end of the load cell",
        "L0_1_m,L0_2_m,L0_3_m,L0_4_m,x_m,y_m,theta_deg\n1,1,1,1,0,0,3\n": "a point mass has no orientation",
        "L0_1_m,L0_2_m,L0_3_m,L0_4_m,x_m,y_m,L0_5_m\n1,1,1,1,0,0,3\n": "cables 1..4",
        "L0_1_m,L0_2_m,L0_3_m,L0_4_m,x_m,y_m\n1,1,1,1,0\n": "row 1, column y_m: missing value",
    }
    for text, want in cases.items():
        f.write_text(text)
        with pytest.raises(UsageError, match=want.replace("(", r"\(").replace(")", r"\)")):
            read_measurements(f, sc.robot)
    with pytest.raises(UsageError, match="unknown parameter group"):
        calibrate(sc, meas, ["anchors", "gravity"])
    with pytest.raises(UsageError, match="point-mass"):
        calibrate(sc, meas, ["attachments"])


def test_length_offset_converts_commanded_to_unstretched_lengths(tmp_path, capsys):
    text = PLANAR.read_text().replace("{name: upper-left, anchor: [0.0, 2.3]}",
                                      "{name: upper-left, anchor: [0.0, 2.3], length_offset: 0.004}")
    off = tmp_path / "off.yaml"
    off.write_text(text)
    r = load_scenario(off).robot
    assert r.cables[0].length_offset == 0.004 and r.cables[1].length_offset == 0.0
    L = ["2.3", "2.3", "2.3", "2.3"]
    _, a, _ = cli(["dk", off, "--lengths", *L, "--json"], capsys)
    _, b, _ = cli(["dk", PLANAR, "--lengths", "2.304", *L[1:], "--json"], capsys)
    import json

    assert json.loads(a)["position"] == json.loads(b)["position"]
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("length_offset: 0.004", "length_offset: four"))
    code, _, err = cli(["validate", bad], capsys)
    assert code == 2 and "cable 1.length_offset: must be a number" in err


def test_calibrate_command_writes_a_valid_scenario_and_fails_cleanly(tmp_path, capsys):
    out = tmp_path / "cal"
    meas = SCENARIOS / "calib_planar4_measurements.csv"
    code, text, _ = cli(["calibrate", PLANAR, meas, "--out", out, "--quiet"], capsys)
    assert code == 0 and "rank 14 of 14" in text
    assert sorted(p.name for p in out.iterdir()) == ["calibrated.yaml", "calibration.json", "report.md", "residuals.png"]
    cal = load_scenario(out / "calibrated.yaml")
    truth = load_scenario(SCENARIOS / "calib_planar4_truth.yaml")
    # the calibrated model's DK at a measured pose's commanded lengths, against the truth's
    row = read_measurements(meas, cal.robot).subset([7])
    got = [cli(["dk", s, "--lengths", *map(str, row.lengths[0]), "--json"], capsys)[1] for s in
           (out / "calibrated.yaml", SCENARIOS / "calib_planar4_truth.yaml", PLANAR)]
    import json

    p_cal, p_true, p_nom = (np.array(json.loads(g)["position"]) for g in got)
    assert np.linalg.norm(p_cal - p_true) < 5e-4 < np.linalg.norm(p_nom - p_true)
    assert cal.robot.cables[0].length_offset != 0 and truth.robot.n == cal.robot.n
    for args, want in ((["--estimate", "anchors,wind"], "unknown parameter group"),
                       (["--estimate", "attachments"], "point-mass")):
        bad = tmp_path / "bad"
        code, _, err = cli(["calibrate", PLANAR, meas, "--out", bad, *args], capsys)
        assert code == 2 and one_line_error(err) and want in err and not bad.exists()
    broken = tmp_path / "m.csv"
    broken.write_text(meas.read_text().replace("\n1.", "\nx1.", 1))
    code, _, err = cli(["calibrate", PLANAR, broken, "--out", tmp_path / "bad"], capsys)
    assert code == 2 and one_line_error(err) and f"{broken}: row 1, column L0_1_m: not a number" in err


def test_outputs_add_commanded_lengths_only_where_offsets_are_given(tmp_path, capsys):
    import json

    off = tmp_path / "off.yaml"
    off.write_text(PLANAR.read_text().replace("{name: upper-left, anchor: [0.0, 2.3]}",
                                              "{name: upper-left, anchor: [0.0, 2.3], length_offset: 0.004}"))
    targets = tmp_path / "t.csv"
    targets.write_text("x,y\n2.0,1.15\n")
    for scenario, has in ((off, True), (PLANAR, False)):
        code, out, _ = cli(["ik", scenario, "--target", "2.0", "1.15", "--json"], capsys)
        d = json.loads(out)
        assert code == 0 and ("commanded_lengths" in d) == has
        if has:
            L0 = [c["L0"] for c in d["cables"]]
            assert d["commanded_lengths"] == pytest.approx([L0[0] - 0.004, *L0[1:]], abs=1e-15)
        code, out, _ = cli(["ik", scenario, "--targets", targets, "--no-sag-cost", "--quiet"], capsys)
        head = out.splitlines()[0].split(",")
        assert code == 0 and ("L_cmd_1_m" in head) == has
        if has:
            row = dict(zip(head, out.splitlines()[1].split(",")))
            assert float(row["L_cmd_1_m"]) == pytest.approx(float(row["L0_1_m"]) - 0.004, abs=1e-12)
    samples = tmp_path / "p.csv"
    samples.write_text("t,x,y\n0,2.0,1.15\n0.1,2.01,1.15\n0.2,2.02,1.16\n")
    code, _, _ = cli(["path", off, samples, "--out", tmp_path / "path", "--quiet", "--no-sag-cost"], capsys)
    head = (tmp_path / "path" / "path.csv").read_text().splitlines()[0].split(",")
    assert code == 0 and "L_cmd_1_m" in head
    assert json.loads((tmp_path / "path" / "path.json").read_text())["columns"] == head


def test_workspace_csv_adds_commanded_lengths_where_offsets_are_given(tmp_path, capsys):
    off = tmp_path / "off.yaml"
    off.write_text(PLANAR.read_text().replace("{name: upper-left, anchor: [0.0, 2.3]}",
                                              "{name: upper-left, anchor: [0.0, 2.3], length_offset: 0.004}"))
    for scenario, has in ((off, True), (PLANAR, False)):
        out = tmp_path / ("with" if has else "without")
        code, _, _ = cli(["workspace", scenario, "--grid", "1.5", "2.5", "2", "0.9", "1.3", "2", "--jobs", "1",
                          "--quiet", "--out", out], capsys)
        lines = (out / "workspace.csv").read_text().splitlines()
        head = lines[0].split(",")
        assert code in (0, 3) and ("L_cmd_1_m" in head) == has
        assert any(",reached," in line for line in lines[1:])
        for line in lines[1:] if has else ():
            row = dict(zip(head, line.split(",")))
            if row["status"] == "reached":
                assert float(row["L_cmd_1_m"]) == pytest.approx(float(row["L0_1_m"]) - 0.004, abs=1e-12)
                assert row["L_cmd_2_m"] == row["L0_2_m"] or float(row["L_cmd_2_m"]) == float(row["L0_2_m"])


def test_export_header_gives_the_winch_zeros(tmp_path):
    import shutil
    import subprocess

    from cdpm_nlp.export.build import export_c
    from cdpm_nlp.model.scenario import parse_scenario

    text = (SCENARIOS / "csb.yaml").read_text()
    for offset, has in ((0.004, True), (None, False)):
        sc = parse_scenario(text if offset is None else
                            text.replace("anchor: [0.0, 0.0]", f"anchor: [0.0, 0.0], length_offset: {offset}", 1))
        out = tmp_path / ("with" if has else "without")
        _, files = export_c(sc, out)
        h = next(f for f in files if f.suffix == ".h")
        assert ("CDPM_CSB_LENGTH_OFFSET {0.004, 0.0, 0.0, 0.0}" in h.read_text()) == has
        if has and shutil.which("cc"):
            main = out / "use.c"
            main.write_text(f'#include "{h.name}"\nstatic const double zero[CDPM_CSB_N] = CDPM_CSB_LENGTH_OFFSET;\n'
                            "int main(void) { return zero[0] == 0.004 ? 0 : 1; }\n")
            subprocess.run(["cc", "-std=c99", "-fsyntax-only", "-I", str(out), str(main)], check=True)


def test_chi2_quantile_matches_scipy_and_the_core_needs_no_scipy():
    import subprocess
    import sys

    from scipy.stats import chi2

    from cdpm_nlp.calibrate.chi2 import chi2_quantile

    for p in (0.5, 0.9, 0.9999):
        for k in (1, 2, 3, 6, 9, 30):
            assert chi2_quantile(p, k) == pytest.approx(chi2.ppf(p, k), rel=1e-9)
    # the calibration imports without SciPy (a core install: casadi, numpy, matplotlib)
    code = ("import sys; sys.modules['scipy'] = None; import cdpm_nlp.calibrate.run, cdpm_nlp.cli.calibrate; "
            "print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "ok"
