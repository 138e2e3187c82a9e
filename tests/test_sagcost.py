"""What ignoring sag costs (sagcost.py): straight-cable lengths given to the real robot."""
from __future__ import annotations

import numpy as np
import pytest

from cdpm_nlp import Cable, DirectSolver, InverseSolver, Robot
from cdpm_nlp.sagcost import SagCostSolver, straight_robot
from cdpm_nlp.scenario import load_scenario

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
def test_closed_form_straight_lengths_equal_the_straight_ik(name):
    """Where the least-norm tensions are strictly within their bounds the sag cost uses them in
    closed form: the lengths and the error equal those of the straight-cable IK (the NLP) within
    1e-9 m, and the closed form is used at most targets (it is not a dead branch)."""
    from cdpm_nlp.body_sagcost import BodySagCostSolver

    sc = load_scenario(f"scenarios/{name}.yaml")
    rng = np.random.default_rng(4)
    if name == "csb":
        solver = SagCostSolver(sc.robot, sc.inverse)
        pts = [(rng.uniform(0.2, 1.8), rng.uniform(-2.0, -0.4)) for _ in range(12)]
        closed = [solver._closed_form(p) is not None for p in pts]
        args = [(p,) for p in pts]
    else:
        solver = BodySagCostSolver(sc.robot, sc.inverse)
        lo, hi = (np.array([-3.0, -2.0, 1.0]), np.array([3.0, 2.0, 3.0])) if name == "cogiro8" else \
            (np.array([10.0, 10.0, 5.0]), np.array([50.0, 40.0, 20.0]))
        pts = [rng.uniform(lo, hi) for _ in range(8)]
        closed = [solver._closed_form(p, None) is not None for p in pts]
        args = [(p, None) for p in pts]
    assert sum(closed) >= len(pts) // 2
    for a, c in zip(args, closed):
        fast, _ = solver.at(*a)
        keep = solver._closed_form
        solver._closed_form = lambda *x: None
        try:
            slow, _ = solver.at(*a)
        finally:
            solver._closed_form = keep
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
        c, warm = sag.at(t, warm)
        if k >= 2:
            assert warm[1] is not None and warm[1][1] is not None  # chained: the continuation ran
        ref = cold.at(t)[0]
        assert np.max(np.abs(c.position - ref.position)) <= 1e-9 and abs(c.error - ref.error) <= 1e-9
