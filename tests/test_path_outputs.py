"""One path run and one set of path outputs for every robot kind (issue 24): the planar point mass
(paths.follow), a rigid platform and a spatial point mass (paths.pose) give path.csv headers built
by one rule from the robot's axes, and path.json metadata with the same keys."""
from __future__ import annotations

import numpy as np
import pytest

from cdpm_nlp import load_scenario
from cdpm_nlp.model.paths import PLANAR_AXES, SPATIAL_AXES, PathSamples, velocities
from cdpm_nlp.paths import solve_path
from cdpm_nlp.paths.run import PathRun
from cdpm_nlp.reports.path import path_csv, path_metadata

from .conftest import SCENARIOS

# scenario, the path's start [m], its step per sample [m]
KINDS = {"csb": ((1.0, -1.2), (0.01, 0.0)), "planar_rigid4": ((2.0, 1.5), (0.01, 0.0)),
         "crane4": ((30.0, 25.0, 10.0), (-0.05, 0.0, 0.02))}


def _header_rule(robot, sag: bool) -> list[str]:
    """The rule, written out: t_s, x_m, y_m(, z_m), a rigid platform's angles in deg, per cable the
    same five columns, then sag_error_m (with the sag cost), status and branch_jump."""
    angles = ([] if not robot.rigid else ["theta_deg"] if robot.dim == 2 else ["roll_deg", "pitch_deg", "yaw_deg"])
    cables = [c for i in range(1, robot.n + 1) for c in (f"L0_{i}_m", f"dL0dt_{i}_m_per_s", f"tension_end_{i}_N",
                                                         f"tension_anchor_{i}_N", f"lambda_{i}")]
    return ["t_s", *("x_m", "y_m", "z_m")[:robot.dim], *angles, *cables, *(["sag_error_m"] if sag else []),
            "status", "branch_jump"]


def _keys(d: dict, prefix: str = "") -> set[str]:
    """Every key of the metadata, nested ones as a.b (the summary's lists of records not entered)."""
    out = set()
    for k, v in d.items():
        out.add(prefix + k)
        if isinstance(v, dict) and k != "fixed":
            out |= _keys(v, f"{prefix}{k}.")
    return out


@pytest.fixture(scope="module")
def runs():
    out = {}
    for name, (start, step) in KINDS.items():
        sc = load_scenario(SCENARIOS / f"{name}.yaml")
        t = np.linspace(0.0, 0.2, 5)
        pos = np.asarray(start) + np.arange(t.size)[:, None] * np.asarray(step)
        samples = PathSamples(t, pos, velocities(t, pos), None, SPATIAL_AXES if sc.robot.dim == 3 else PLANAR_AXES,
                              velocity_exact=False)
        options = {} if sc.robot.planar_point else {"compiled": False}
        out[name] = sc, solve_path(sc, samples, sag_cost=name != "crane4", **options)
    return out


def test_every_kind_gives_one_run_type_with_its_orientation_columns(runs):
    for name, (sc, run) in runs.items():
        assert type(run) is PathRun, name
        assert run.counts["reached"] == len(run.t), name
        assert run.angles.shape == (len(run.t), sc.robot.n_angles), name
        assert run.free is False  # commanded (zero) orientation, or none


def test_path_csv_headers_follow_one_rule_and_json_has_one_key_set(runs):
    keys = {}
    for name, (sc, run) in runs.items():
        lines = path_csv(run, sc.robot).splitlines()
        head = lines[0].split(",")
        assert head == _header_rule(sc.robot, run.sag_error is not None), name
        assert all(len(r.split(",")) == len(head) for r in lines[1:]) and len(lines) == len(run.t) + 1
        meta = path_metadata(sc, run)
        assert meta["columns"] == head, name
        assert meta["dimension"] == sc.robot.dim and meta["platform"] == sc.robot.platform
        assert (meta["orientation"] is None) == (not sc.robot.rigid)
        keys[name] = _keys(meta)
    first = keys["csb"]
    assert {"dimension", "platform", "orientation", "settings.rates", "summary.reached"} <= first
    for name, k in keys.items():
        assert k == first, (name, sorted(k ^ first))


def test_targets_csv_is_path_csvs_rule_without_time_rates_and_jumps(runs):
    from cdpm_nlp.paths.any_kind import solve_targets
    from cdpm_nlp.paths.run import TargetsRun
    from cdpm_nlp.reports.path import targets_csv

    for name, (sc, _) in runs.items():
        start = KINDS[name][0]
        run = solve_targets(sc, [(np.asarray(start, dtype=float), None)], sag_cost=False)
        assert type(run) is TargetsRun and run.angles.shape == (1, sc.robot.n_angles), name
        head = targets_csv(run, sc.robot).splitlines()[0].split(",")
        want = [c for c in _header_rule(sc.robot, False) if c not in ("t_s", "branch_jump") and "dL0dt" not in c]
        assert head == [*want[:-1], "required_lambda", "status"], name
