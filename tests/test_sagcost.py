"""What ignoring sag costs (straight.solver): straight-cable lengths given to the real robot."""
from __future__ import annotations

import numpy as np
import pytest

from cdpm_nlp import Cable, DirectSolver, InverseSolver, Robot
from cdpm_nlp.straight.closed import closed_form
from cdpm_nlp.straight.cost import straight_robot
from cdpm_nlp.straight.solver import SagCostSolver
from cdpm_nlp.model.scenario import load_scenario

ANCHORS = [(0.0, 0.0), (0.5, -0.1), (1.25, 0.25), (2.0, 0.15)]


def _robot(m: float) -> Robot:
    return Robot(tuple(Cable(a, 5e4, m) for a in ANCHORS), 2.0)


def test_weightless_cables_cost_nothing():
    """With massless cables the straight model is the model: the error is rounding."""
    c, _ = SagCostSolver(_robot(0.0)).at((1.0, -1.0))
    assert c.error < 1e-9


def test_heavy_cables_miss_the_target_by_the_dk_distance():
    robot = _robot(0.5)
    c, _ = SagCostSolver(robot).at((1.0, -1.0))
    assert c.error > 1e-4  # 0.5 kg/m on 1-2 m cables carrying 2 kg: millimetres at least
    d = DirectSolver(robot).solve(c.lengths)  # the reported position is the real robot's DK
    assert np.allclose(d.position, c.position, atol=1e-9)
    assert abs(np.hypot(*(d.position - (1.0, -1.0))) - c.error) < 1e-12
    # the lengths are the straight model's exact IK: on the weightless copy they reach the target
    straight = DirectSolver(straight_robot(robot)).solve(c.lengths, trial=(1.0, -1.0))
    assert np.hypot(*(straight.position - (1.0, -1.0))) < 1e-9


def test_heavier_cables_cost_more():
    errs = [SagCostSolver(_robot(m)).at((1.0, -1.0))[0].error for m in (0.05, 0.5, 2.0)]
    assert errs[0] < errs[1] < errs[2]


def test_mirror_symmetry():
    robot = _robot(0.5)
    mirrored = robot.mirrored()
    a, _ = SagCostSolver(robot).at((1.2, -1.1))
    b, _ = SagCostSolver(mirrored).at((-1.2, -1.1))
    assert abs(a.error - b.error) < 1e-9 * max(a.error, 1e-12)
    assert np.allclose(a.position * [-1, 1], b.position, atol=1e-9)


def test_unreachable_straight_target_is_reported_not_raised():
    c, _ = SagCostSolver(_robot(0.5)).at((-1.0, -1.0))  # beside every anchor
    assert np.isnan(c.error) and c.lengths is None and "unreachable" in c.reason
    assert InverseSolver(_robot(0.5)).solve((-1.0, -1.0)).status.value == "unreachable"


@pytest.mark.parametrize("name", ["csb", "cogiro8", "crane4"])
def test_closed_form_straight_lengths_equal_the_straight_ik(name, monkeypatch):
    """Where the least-norm tensions are strictly within their bounds the sag cost uses them in
    closed form: the lengths and the error equal those of the straight-cable IK (the NLP) within
    1e-9 m, and the closed form is used at most targets (it is not a dead branch)."""
    from cdpm_nlp.straight import solver as module

    sc = load_scenario(f"scenarios/{name}.yaml")
    rng = np.random.default_rng(4)
    solver = SagCostSolver(sc.robot, sc.inverse)
    if name == "csb":
        pts = [np.array([rng.uniform(0.2, 1.8), rng.uniform(-2.0, -0.4)]) for _ in range(12)]
    else:
        lo, hi = (np.array([-3.0, -2.0, 1.0]), np.array([3.0, 2.0, 3.0])) if name == "cogiro8" else \
            (np.array([10.0, 10.0, 5.0]), np.array([50.0, 40.0, 20.0]))
        pts = [rng.uniform(lo, hi) for _ in range(8)]
    closed = [closed_form(sc.robot, solver._bounds, p, np.zeros(sc.robot.n_angles)) is not None for p in pts]
    assert sum(closed) >= len(pts) // 2
    for p in pts:
        fast, _ = solver.at(p)
        with monkeypatch.context() as m:
            m.setattr(module, "closed_form", lambda *x: None)
            slow, _ = solver.at(p)
        assert (fast.lengths is None) == (slow.lengths is None)
        if fast.lengths is not None:
            np.testing.assert_allclose(fast.lengths, slow.lengths, atol=1e-9)
            assert abs(fast.error - slow.error) < 1e-9


@pytest.mark.parametrize("name", ["csa", "csb"])
def test_a_chain_of_targets_gives_the_sag_costs_of_one_off_solves(name):
    """Along a chain the DK continues from the last two equilibria by Newton's method on the whole
    square system (a secant predictor); each sample's position equals a cold DK's (the equilibrium
    of a point mass is unique), on the paper's robots: CSB's light, stretchy cables too."""
    sc = load_scenario(f"scenarios/{name}.yaml")
    sag, cold = SagCostSolver(sc.robot, sc.inverse), SagCostSolver(sc.robot, sc.inverse)
    warm = None
    for k, s in enumerate(np.linspace(0.0, 1.0, 12)):
        t = (0.7 + 0.5 * s, -1.0 - 0.2 * s)
        c, warm = sag.at(t, warm=warm)
        if k >= 2:
            assert warm[1] is not None and warm[1][1] is not None  # chained: the continuation ran
        ref = cold.at(t)[0]
        assert np.max(np.abs(c.position - ref.position)) <= 1e-9 and abs(c.error - ref.error) <= 1e-9


@pytest.mark.parametrize("name", ["csa", "csb"])
def test_many_targets_at_once_give_the_sag_costs_of_one_off_solves(name):
    """``along`` (every DK of a grid column or a path together, each from its own target) gives
    each target's one-off sag cost within 1e-9 m; the batch solves every target it takes (those
    with the straight model in closed form, most of them); the others (a cable at its tension
    bound, or beside every anchor: no straight solution) fall back to one-off solves."""
    from cdpm_nlp.direct import batch as dk_batch

    sc = load_scenario(f"scenarios/{name}.yaml")
    xs = sc.robot.anchors[:, 0]
    pts = [(x, y) for x in np.linspace(xs.min() + 0.05, xs.max() - 0.05, 7) for y in (-0.4, -1.0, -1.7)]
    pts.append((xs.min() - 1.0, -1.0))  # beside every anchor: no straight-cable solution
    calls = []
    orig = dk_batch.solve_many

    def spy(*a, **k):
        out = orig(*a, **k)
        calls.append(out)
        return out

    import cdpm_nlp.straight.solver as module

    module.solve_many = spy
    try:
        many = SagCostSolver(sc.robot, sc.inverse).along(pts)
    finally:
        module.solve_many = orig
    assert len(calls) == 1 and calls[0].solved.all() and calls[0].solved.size >= len(pts) // 2
    for t, c in zip(pts, many):
        ref = SagCostSolver(sc.robot, sc.inverse).at(t)[0]
        if np.isnan(ref.error):
            assert np.isnan(c.error) and c.reason == ref.reason
            continue
        assert np.max(np.abs(c.position - ref.position)) <= 1e-9 and abs(c.error - ref.error) <= 1e-9
        assert np.max(np.abs(c.lengths - ref.lengths)) <= 1e-12 * np.max(ref.lengths)


def test_batch_check_matches_the_one_off_check():
    """``dk_batch.check_many`` is ``body_check.check(...).ok`` stacked: on solved equilibria and on
    perturbed ones (a length, a force, the position), point mass and rigid platform alike."""
    from cdpm_nlp.statics.verify import check, position_tol
    from cdpm_nlp.direct.pose import BodyDirect
    from cdpm_nlp.direct.batch import check_many
    from cdpm_nlp.model.robot import Robot
    from cdpm_nlp.model.scenario import load_scenario as load

    cases = []
    for name in ("csb", "cogiro8", "planar_rigid4"):
        sc = load(f"scenarios/{name}.yaml")
        r = sc.robot.unbounded() if sc.robot.planar_point else sc.robot
        t = sc.targets[0]
        pos = np.asarray(getattr(t, "position", t), dtype=float)
        L0 = np.linalg.norm(r.attachment_world(pos, np.zeros(r.n_angles)) - r.anchors, axis=1) * 1.01
        d = BodyDirect(r).solve(L0, start=(pos, np.zeros(r.n_angles)))
        assert d.solved
        rng = np.random.default_rng(5)
        P, A, F, L = [], [], [], []
        for k in range(12):
            p, a, f, l = d.position.copy(), d.angles.copy(), d.forces.copy(), L0.copy()
            if k % 4 == 1:
                l[k % r.n] *= 1 + 10 ** rng.uniform(-12, -6)
            elif k % 4 == 2:
                f[k % r.n, -1] *= 1 + 10 ** rng.uniform(-12, -6)
            elif k % 4 == 3:
                p[0] += r.span * 10 ** rng.uniform(-13, -8)
            P.append(p), A.append(a), F.append(f), L.append(l)
        got = check_many(r, np.array(P), np.array(A).reshape(12, r.n_angles), np.array(F), np.array(L))
        want = [check(r, p, a, f[:, :-1], f[:, -1], l).ok(position_tol(r)) for p, a, f, l in zip(P, A, F, L)]
        assert list(got) == want
        cases.append(sum(want))
    assert all(0 < c < 12 for c in cases)  # both outcomes occur


@pytest.mark.parametrize("per_pose", [True, False])
@pytest.mark.parametrize("name", ["cogiro8", "planar_rigid4", "crane4"])
def test_many_poses_at_once_give_the_sag_costs_of_one_off_solves(name, per_pose):
    """The body robots' ``along``: each pose's one-off sag cost (position within 1e-9 m, rotation
    within 1e-7 deg), outside poses included; orientations given per pose for a rigid platform
    (``per_pose``), or one for all (the closed forms stacked)."""
    sc = load_scenario(f"scenarios/{name}.yaml")
    r = sc.robot
    first = np.asarray(sc.targets[0].position, dtype=float)
    rng = np.random.default_rng(11)
    pts = first + rng.uniform(-0.15, 0.15, (8, r.dim)) * r.span * 0.5
    pts[-1] = first + 3.0 * r.span * np.eye(r.dim)[0]  # far outside: no straight-cable solution
    angles = rng.uniform(-0.05, 0.05, (8, r.n_angles)) if r.rigid and not r.orientation_from_equilibrium else None
    if not per_pose and angles is not None:
        angles = np.broadcast_to(angles[0], angles.shape).copy()
    many = SagCostSolver(r, sc.inverse).along(pts, angles)
    for k, c in enumerate(many):
        ref = SagCostSolver(r, sc.inverse).at(pts[k], None if angles is None else angles[k])[0]
        if np.isnan(ref.error):
            assert np.isnan(c.error)
            continue
        assert np.max(np.abs(c.position - ref.position)) <= 1e-9 and abs(c.error - ref.error) <= 1e-9
        if r.rigid:
            assert abs(c.rotation_error_deg - ref.rotation_error_deg) <= 1e-7
        else:  # a point mass has no orientation
            assert c.rotation_error_deg is None and c.angles is None and "rotation_error_deg" not in c.to_dict()
    assert sum(np.isfinite(c.error) for c in many) >= 5


def test_the_planar_point_mass_gives_the_same_sag_cost_by_its_exact_and_the_general_strategies(monkeypatch):
    """One solver for every kind: CSB as the planar point mass (``inverse.scan``, ``direct.paper``)
    and routed through the general strategies (``inverse.pose``, ``direct.pose``; ``general``) gives
    the same straight lengths and sag error within 1e-9 m, one target at a time, with the closed
    form and without it (the straight IK of each strategy), and for a list at once."""
    from cdpm_nlp.straight import solver as module

    sc = load_scenario("scenarios/csb.yaml")
    exact = SagCostSolver(sc.robot, sc.inverse)
    general = SagCostSolver(sc.robot, sc.inverse, general=True)
    assert exact._paper and not general._paper
    pts = np.array([(0.4, -0.6), (1.0, -1.2), (1.6, -1.8), (1.3, -0.5)])

    def same(a, b):
        assert a.reason == b.reason and not a.reason, (a.reason, b.reason)
        assert np.max(np.abs(a.lengths - b.lengths)) <= 1e-9
        assert abs(a.error - b.error) <= 1e-9 and a.error > 1e-6  # a real sag cost, not rounding
        assert a.to_dict().keys() == b.to_dict().keys() and "rotation_error_deg" not in a.to_dict()

    for p in pts:
        same(exact.at(p)[0], general.at(p)[0])
        with monkeypatch.context() as m:
            m.setattr(module, "closed_form", lambda *x: None)
            same(exact.at(p)[0], general.at(p)[0])
    for a, b in zip(exact.along(pts), general.along(pts)):
        same(a, b)
