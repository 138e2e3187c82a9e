"""Exact rates dL0/dt of the inverse solution (sensitivity.py) against central finite differences."""
from __future__ import annotations

import numpy as np
import pytest

from cdpm_nlp import Cable, InverseSolver, Robot
from cdpm_nlp.inverse.rates import length_rates

FRAME = Robot(tuple(Cable(a, 2e6, 0.5) for a in [(0.0, 0.0), (10.0, 0.0), (10.0, 5.0), (0.0, 5.0)]), 20.0)


def _fd(ik, res, v, h, **kw):
    t, v = np.asarray(res.target), np.asarray(v)
    plus = ik.solve(t + h * v, objective=res.objective, warm=res.warm, required=False, **kw)
    minus = ik.solve(t - h * v, objective=res.objective, warm=res.warm, required=False, **kw)
    assert plus.reached and minus.reached
    return (plus.raw[2] - minus.raw[2]) / (2 * h)


@pytest.mark.parametrize("name, target, v, objective, kw", [
    ("csb", (0.9, -1.3), (0.3, -0.1), "sum", {}),
    ("csb", (0.9, -1.3), (0.3, -0.1), "max", {}),
    ("csb", (1.4, -0.8), (-0.2, 0.25), "tension", {}),
    ("csa", (0.5, -1.0), (0.1, 0.2), "sum", {}),
    ("csa", (0.5, -1.0), (0.1, 0.2), "max", {}),
    ("csb", (0.9, -1.3), (0.3, -0.1), "sum", {"fixed": {3: 1.001}}),
])
def test_rates_match_finite_differences(request, name, target, v, objective, kw):
    sc = request.getfixturevalue(name)
    ik = InverseSolver(sc.robot, sc.inverse)
    res = ik.solve(target, objective=objective, **kw)
    rate = length_rates(ik, res, v)
    assert rate is not None
    fd = _fd(ik, res, v, 1e-6, **kw)
    np.testing.assert_allclose(rate, fd, rtol=1e-6, atol=1e-9 * np.max(np.abs(fd)))


def test_rates_with_active_bounds():
    """Lambda at lambda_max (lengths follow the moving bound) and tensions at the cap."""
    ik = InverseSolver(FRAME)
    for objective in ("tension", "sum"):
        res = ik.solve((4.0, 2.2), objective=objective)
        assert res.reached and res.active, res.active
        rate = length_rates(ik, res, (0.2, 0.1))
        assert rate is not None
        np.testing.assert_allclose(rate, _fd(ik, res, (0.2, 0.1), 1e-6), rtol=1e-5, atol=1e-9)


def test_rates_are_linear_in_the_velocity(csb):
    ik = InverseSolver(csb.robot, csb.inverse)
    res = ik.solve((0.9, -1.3))
    a, b = length_rates(ik, res, (1.0, 0.0)), length_rates(ik, res, (0.0, 1.0))
    np.testing.assert_allclose(length_rates(ik, res, (0.3, -0.7)), 0.3 * a - 0.7 * b, rtol=1e-12, atol=1e-15)


def test_no_rate_without_a_solution(csa):
    ik = InverseSolver(csa.robot, csa.inverse)
    assert length_rates(ik, ik.solve((-1.0, -1.0)), (1.0, 0.0)) is None
