"""What ignoring sag costs (sagcost.py): straight-cable lengths given to the real robot."""
from __future__ import annotations

import numpy as np

from cdpm_nlp import Cable, DirectSolver, InverseSolver, Robot
from cdpm_nlp.sagcost import SagCostSolver, straight_robot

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
