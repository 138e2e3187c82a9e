"""The body DK from a start (issue 25): it returns the equilibrium it starts near, and ``solve_all`` /
``dk --all`` list the others.

Acceptance: from any start within 2 % of the span in position and 3 deg per angle of a stable
equilibrium, DK returns that equilibrium. Checked on seeded random rigid robots
(tests/reference/random_rigid.py: a few here, many in benchmarks/dk_audit.py) and on CoGiRo's
own targets from the issue's offsets: the DK answer must be the IK pose (1e-7 m, 1e-6 deg)
whenever that pose is a stable equilibrium.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cdpm_nlp import DirectSolver, InverseSolver, load_scenario
from cdpm_nlp.direct.pose_chart import angles_of, cayley, turn_angle
from cdpm_nlp.model.rotations import rotation
from cdpm_nlp.statics.verify import check, position_tol
from tests.reference.random_rigid import cases, same_pose

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def cogiro():
    sc = load_scenario(ROOT / "scenarios" / "cogiro8.yaml")
    ik = InverseSolver(sc.robot, sc.inverse)
    return sc, {k: ik.solve(t.position, t.orientation) for k, t in enumerate(sc.targets)}


def test_chart_helpers_round_trip():
    rng = np.random.default_rng(3)
    for _ in range(20):
        a = rng.uniform(-np.pi, np.pi, 3)
        a[1] = rng.uniform(-np.pi / 2, np.pi / 2)
        R = np.array(rotation(a, 3))
        assert np.allclose(rotation(angles_of(R), 3), R, atol=1e-12)
        w = rng.normal(size=3)
        C = cayley(w, 3)
        assert np.allclose(C @ C.T, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(C), 1.0)
    # gimbal lock: pitch exactly -90 deg still gives a rotation that reproduces the matrix
    R = np.array(rotation([0.3, -np.pi / 2, 0.4], 3))
    assert np.allclose(rotation(angles_of(R), 3), R, atol=1e-12)
    assert turn_angle(np.eye(3), np.array(rotation([0, 0, 0.5], 3))) == pytest.approx(0.5)


@pytest.mark.parametrize("k,offset", [(0, (-0.3, 0.2, -0.2)), (1, (0.3, -0.3, 0.3)), (2, (0.5, 0.0, 0.0)),
                                      (3, (0.5, 0.0, 0.0)), (3, (0.3, -0.3, 0.3))])
def test_cogiro_offset_starts_return_the_ik_pose(cogiro, k, offset):
    """The issue's cases (IPOPT ended at pitch -90 deg, at roll -119 deg, or failed there)."""
    sc, ik = cogiro
    res = ik[k]
    assert res.reached and res.stable
    L0 = [c.L0 for c in res.cables]
    d = DirectSolver(sc.robot).solve(L0, start=res.position + np.array(offset),
                                     orientation=np.degrees(res.angles) + 1.0)
    assert d.solved and d.stable
    assert np.linalg.norm(d.position - res.position) < 1e-7
    assert np.max(np.abs(np.array(d.orientation) - np.degrees(res.angles))) < 1e-6
    assert d.verification.ok(position_tol(sc.robot))


def test_default_is_the_stable_equilibrium_near_the_estimate(cogiro):
    sc, ik = cogiro
    for k in (1, 3):  # without --start: a tumbled equilibrium or the iteration limit before
        res = ik[k]
        d = DirectSolver(sc.robot).solve([c.L0 for c in res.cables])
        assert d.solved and d.stable
        assert np.linalg.norm(d.position - res.position) < 1e-7


@pytest.mark.parametrize("seed,k,kind", [(11, 0, "cogiro"), (11, 3, "cogiro"), (11, 2, "spatial"), (11, 1, "planar"),
                                         (11, 2, "planar")])
def test_random_robots_offset_starts(seed, k, kind):
    found = cases(seed, k, kind, targets=3, starts=2)
    stable = [c for c in found if c.stable]
    assert stable, "the generator must give this robot a reached, stable IK pose"
    for c in stable:
        ds = DirectSolver(c.robot)
        for pos, deg in c.starts:
            d = ds.solve(c.lengths, start=pos, orientation=deg)
            assert same_pose(d, c), (c.robot.name, pos, deg, d.status, d.position)
            assert d.stable


def test_solve_all_lists_ik_pose_and_tumbled_equilibria(cogiro):
    sc, ik = cogiro
    res = ik[0]
    r = sc.robot
    L0 = [c.L0 for c in res.cables]
    eq = DirectSolver(r).solve_all(L0)
    assert not eq.complete and "not proven complete" in eq.statement
    assert eq.starts >= 16 and 0 < eq.converged <= eq.starts
    first = eq.equilibria[0]
    assert first.stable and np.linalg.norm(first.position - res.position) < 1e-7
    tumbled = [e for e in eq.equilibria if turn_angle(np.eye(3), np.array(rotation(e.angles, 3))) > np.radians(60)]
    assert tumbled, "the tumbled equilibria"
    for e in eq.equilibria:  # each verified, classified by its stiffness, distinct, wrapped angles
        h = np.array([c.h for c in e.cables])
        V = np.array([c.V for c in e.cables])
        assert check(r, e.position, e.angles, h, V, np.array(L0)).ok(position_tol(r))
        assert e.stable == bool(np.all(e.stiffness_eigenvalues > 0))
        assert all(-180 < a <= 180 for a in e.orientation)
    stable_first = [e.stable for e in eq.equilibria]
    assert stable_first == sorted(stable_first, reverse=True)
    for i, a in enumerate(eq.equilibria):
        for b in eq.equilibria[:i]:
            far = np.linalg.norm(a.position - b.position) > 1e-6 * r.span
            assert far or turn_angle(rotation(a.angles, 3).copy(), rotation(b.angles, 3).copy()) > 1e-6
    d = eq.to_dict()
    assert d["search"]["distinct"] == len(eq.equilibria) and d["search"]["complete"] is False


def test_point_masses_have_one_equilibrium():
    for name, L0 in (("crane4", None), ("csa", None)):
        sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
        r = sc.robot
        t = np.array(sc.targets[1].position if hasattr(sc.targets[1], "position") else sc.targets[1])
        ik = InverseSolver(r, sc.inverse).solve(t)
        assert ik.reached
        eq = DirectSolver(r).solve_all([c.L0 for c in ik.cables])
        assert eq.complete and len(eq.equilibria) == 1 and "single equilibrium" in eq.statement
        assert np.linalg.norm(np.asarray(eq.equilibria[0].position) - np.asarray(ik.position)) < 1e-6


def test_cli_dk_all(cogiro, capsys):
    from cdpm_nlp.cli.main import main

    sc, ik = cogiro
    L0 = [str(c.L0) for c in ik[0].cables]
    path = str(ROOT / "scenarios" / "cogiro8.yaml")
    assert main(["dk", path, "--lengths", *L0, "--all", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["search"]["distinct"] == len(d["equilibria"]) >= 2
    assert d["equilibria"][0]["stable"] and abs(d["equilibria"][0]["position"][2] - 2.0) < 1e-7
    assert main(["dk", path, "--lengths", *L0, "--all"]) == 0
    out = capsys.readouterr().out
    assert "not proven complete" in out and "stable" in out
    assert main(["dk", path, "--lengths", *L0, "--all", "--csv", "/tmp/x.csv"]) != 0
