"""The cables' solve at a held pose (``direct.pose_cables``): the unrolled CasADi function behind
``ChartNewton.settle`` must give what the plain Newton loop ``newton_loop`` gives from the same
start (it claims the same iterates), with the square system, dQ/dq and du/dq at that point equal to
a fresh evaluation there. Checked on the spatial point mass crane4, CoGiRo (spatial, rigid) and the
planar rigid platform (and crane4's compiled functions), at poses moved off an equilibrium by up to a few percent of the span (the
trial poses of the DK), from straight-cable forces (hard starts) and first-order predictors.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cdpm_nlp import InverseSolver, load_scenario
from cdpm_nlp.direct.pose import parameters, scales
from cdpm_nlp.direct.pose_cables import newton_loop
from cdpm_nlp.direct.pose_chart import ChartNewton, cayley, stretch_tensions
from cdpm_nlp.model.rotations import rotation
from cdpm_nlp.statics.start import cable_guess

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name, compiled", [("crane4", False), ("cogiro8", False), ("planar_rigid4", False),
                                            ("crane4", True)])
def test_settle_matches_the_newton_loop(name, compiled):
    sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    r = sc.robot
    t = sc.targets[0]
    ik = InverseSolver(r, sc.inverse).solve(t.position, t.orientation) if r.rigid else \
        InverseSolver(r, sc.inverse).solve(t.position)
    assert ik.reached
    L0 = np.array([c.L0 for c in ik.cables])
    Lr, Fr = scales(r, L0)
    chart = ChartNewton(r, np.concatenate([parameters(r, Lr, Fr), L0 / Lr]), Lr, compiled)
    rng = np.random.default_rng(7)
    outcomes = set()
    for k in range(12):
        pos = ik.position + rng.normal(size=r.dim) * (0.002 + 0.01 * (k % 4)) * r.span
        ang = ik.angles + (rng.normal(size=r.n_angles) * np.radians(2.0) if r.rigid else 0.0)
        R = np.array(rotation(ang, r.dim)) if r.rigid else np.eye(r.dim)
        h, V = cable_guess(r, pos, ang, stretch_tensions(r, pos, ang, L0), L0)
        u0 = np.column_stack([h, V]).ravel() / Fr
        z = pos / Lr
        for max_iter, halvings in ((40, 30), (10, 8), (3, 8), (10, 2)):
            got = chart.settle(z, R, u0, 1e-13, max_iter, halvings)
            ref, _ = newton_loop(chart.cable_fun, lambda v: chart._args(z, R, v), u0, r.n, r.dim, 1e-13, max_iter,
                                 halvings)
            assert (got is None) == (ref is None), (k, max_iter, halvings)
            outcomes.add(got is None)
            if got is None:
                continue
            u, g, J, Kq, du = got
            assert np.allclose(u, ref, rtol=1e-9, atol=1e-12)
            g1, J1 = chart.evaluate(z, R, u)
            Kq1, du1 = chart.reduced(J1)
            assert np.max(np.abs(g[:chart.nc])) <= 1e-13
            for a, b in ((g, g1), (J, J1), (Kq, Kq1), (du, du1)):
                assert np.allclose(a, b, rtol=1e-9, atol=1e-12 * max(1.0, float(np.abs(b).max())))
        # a trial pose's start: the first-order predictor from the solved cables nearby
        s = chart.settle(z, R, u0)
        if s is not None:
            d = rng.normal(size=r.dof) * 0.01
            z1 = z - d[:r.dim]
            R1 = cayley(-d[r.dim:], r.dim) @ R if r.rigid else R
            u1 = s[0] - s[4] @ d
            got = chart.settle(z1, R1, u1, 1e-13, 10, 8)
            ref, _ = newton_loop(chart.cable_fun, lambda v: chart._args(z1, R1, v), u1, r.n, r.dim, 1e-13, 10, 8)
            assert (got is None) == (ref is None)
            if got is not None:
                assert np.allclose(got[0], ref, rtol=1e-9, atol=1e-12)
    assert False in outcomes  # the cases solve (and the comparison is not vacuous)
