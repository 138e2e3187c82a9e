"""The active-set Newton method (newton.py) on small NLPs with known answers: its compiled KKT data
against finite differences, exact convergence, and the certification's verdicts."""
import casadi as ca
import numpy as np
import pytest

from cdpm_nlp.compiled import newton
from cdpm_nlp.compiled.fastcall import Packed, pack


def _nlp(f_of, g_of, nx=3, npar=1):
    X, p = ca.SX.sym("x", nx), ca.SX.sym("p", npar)
    return newton.KKT(*newton.kkt_function("test_kkt", X, p, f_of(X, p), g_of(X, p)), compile=False)


def _f(x, p):
    return x[0] ** 2 + x[1] * x[2] + p[0] * ca.sin(x[0]) + 0.5 * x[2] ** 4


def _g(x, p):
    return ca.vertcat(x[0] + x[1] ** 2, x[2] * ca.exp(x[0]))


def test_kkt_data_match_finite_differences():
    kkt = _nlp(_f, _g)
    rng = np.random.default_rng(3)
    p = np.array([0.7])
    for _ in range(5):
        x, lam = rng.normal(size=3), rng.normal(size=2)
        gf, G, J, HL = kkt(x, p, lam)
        h = 1e-6

        def lag_grad(xv):
            g2, _, J2, _ = kkt(xv, p, lam)
            return g2 + J2.T @ lam

        fd_H = np.column_stack([(lag_grad(x + h * e) - lag_grad(x - h * e)) / (2 * h) for e in np.eye(3)])
        fd_J = np.column_stack([(kkt(x + h * e, p, lam)[1] - kkt(x - h * e, p, lam)[1]) / (2 * h) for e in np.eye(3)])
        np.testing.assert_allclose(HL, fd_H, atol=1e-6)
        np.testing.assert_allclose(J, fd_J, atol=1e-7)
        np.testing.assert_allclose(HL, HL.T, atol=1e-14)
        # the residual norms of the step function, for a mask of free variables and active rows
        free, eq, b = np.array([1.0, 0.0, 1.0]), np.array([0.0, 1.0]), np.array([0.0, 0.3])
        M, r, nrm, rp, rd = kkt.step(x, lam, p, free, eq, b)
        rd_np = free * (gf + J.T @ lam)
        rp_np = eq * (G - b)
        assert nrm[0] == pytest.approx(np.sqrt(rd_np @ rd_np + rp_np @ rp_np), rel=1e-13)
        assert rp[0] == pytest.approx(np.abs(rp_np).max(), rel=1e-13)
        assert rd[0] == pytest.approx(np.abs(rd_np).max(), rel=1e-13)
        np.testing.assert_array_equal(M[3:, 3:], 0.0)
        np.testing.assert_array_equal(r[3:], b - G)


def test_equality_constrained_quadratic_in_one_step():
    # min |x - c|^2 s.t. a'x = 1: x* = c + (1 - a'c) a / |a|^2, lam* = -2 (1 - a'c) / |a|^2
    c, a = np.array([0.3, -1.2, 2.0]), np.array([1.0, 2.0, -0.5])
    kkt = _nlp(lambda x, p: ca.sumsqr(x - c), lambda x, p: ca.dot(ca.DM(a), x))
    inf = np.full(3, np.inf)
    act = newton.identify(np.zeros(3), np.zeros(1), -inf, inf, np.ones(1), np.ones(1))
    x_star = c + (1 - a @ c) * a / (a @ a)
    x0 = x_star + np.array([0.05, -0.02, 0.03])  # within the step cap: one Newton step is exact
    r = newton.solve(kkt, np.zeros(1), x0, np.zeros(1), -inf, inf, np.ones(1), np.ones(1), act)
    assert r.ok and r.iterations <= 2, r.reason
    np.testing.assert_allclose(r.x, x_star, atol=1e-14)
    np.testing.assert_allclose(r.lam_g, [-2 * (1 - a @ c) / (a @ a)], atol=1e-14)


def test_nonlinear_problem_converges_to_its_kkt_point():
    # min x0^2 + x1^2 s.t. x0 x1 = 1 (x0, x1 > 0): x* = (1, 1), lam* = -2
    kkt = _nlp(lambda x, p: x[0] ** 2 + x[1] ** 2, lambda x, p: x[0] * x[1], nx=2)
    inf = np.full(2, np.inf)
    act = newton.identify(np.ones(2), np.ones(1), -inf, inf, np.ones(1), np.ones(1))
    r = newton.solve(kkt, np.zeros(1), np.array([3.0, 0.2]), np.zeros(1), -inf, inf, np.ones(1), np.ones(1), act)
    assert r.ok, r.reason
    np.testing.assert_allclose(r.x, [1.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(r.lam_g, [-2.0], atol=1e-12)


def test_a_saddle_point_is_not_certified():
    # stationary point of x0^2 - x1^2 (no constraint that curves it): not a minimum
    kkt = _nlp(lambda x, p: x[0] ** 2 - x[1] ** 2, lambda x, p: x[0] + 0 * x[1], nx=2)
    inf = np.full(2, np.inf)
    free = np.full(1, np.inf)
    act = newton.identify(np.zeros(2), np.zeros(1), -inf, inf, -free, free)
    r = newton.solve(kkt, np.zeros(1), np.array([0.3, 0.4]), np.zeros(1), -inf, inf, -free, free, act)
    assert not r.ok and "Hessian" in r.reason


def test_a_wrong_active_set_is_corrected():
    # min (x - 2)^2 s.t. x <= 3: guessing x <= 3 active gives a multiplier of the wrong sign; the
    # correction releases it and finds x = 2; with x <= 1 the bound is really active (x = 1)
    kkt = _nlp(lambda x, p: (x[0] - 2) ** 2, lambda x, p: x[0], nx=1)
    inf = np.full(1, np.inf)
    guess = newton.ActiveSet(np.zeros(1, bool), np.zeros(1, bool), np.zeros(1, bool), np.ones(1, bool))
    first = newton.solve(kkt, np.zeros(1), np.zeros(1), np.zeros(1), -inf, inf, np.full(1, -inf), np.full(1, 3.0), guess)
    assert not first.ok and "sign" in first.reason and not first.next_active.g_hi[0]
    r = newton.solve_active_set(kkt, np.zeros(1), np.zeros(1), np.zeros(1), -inf, inf, np.full(1, -inf),
                                np.full(1, 3.0), guess)
    assert r.ok and r.x[0] == pytest.approx(2.0, abs=1e-14)
    none = newton.ActiveSet(*(np.zeros(1, bool),) * 4)
    r = newton.solve_active_set(kkt, np.zeros(1), np.zeros(1), np.zeros(1), -inf, inf, np.full(1, -inf),
                                np.full(1, 1.0), none)
    assert r.ok and r.x[0] == pytest.approx(1.0, abs=1e-14) and r.lam_g[0] == pytest.approx(2.0, abs=1e-12)


def test_bound_views_are_overwritten_and_copies_are_not():
    x = ca.SX.sym("x", 2)
    f = Packed(*pack("test_views", [x, ca.SX.sym("q")], [2 * x]), compile=False)
    views, copies = f.bind(np.zeros(1), copy=False), f.bind(np.zeros(1))
    a = views(np.array([1.0, 2.0]))[0]
    c = copies(np.array([1.0, 2.0]))[0]
    views(np.array([5.0, 6.0]))
    np.testing.assert_array_equal(a, [10.0, 12.0])  # the buffer, overwritten by the last call
    np.testing.assert_array_equal(c, [2.0, 4.0])


def test_overdetermined_guess_is_searched_without_repeats():
    # min x0^2 + x1^2 s.t. x0 >= 1, x1 >= 1, x0 + x1 >= 0: all three guessed active is one too
    # many; releasing the row with the smallest start multiplier (the first) is wrong, and so is the
    # second; the search must reach {x0 >= 1, x1 >= 1} (x = (1, 1)) without trying a set twice
    kkt = _nlp(lambda x, p: x[0] ** 2 + x[1] ** 2, lambda x, p: ca.vertcat(x[0], x[1], x[0] + x[1]), nx=2)
    inf = np.full(2, np.inf)
    lbg, ubg = np.array([1.0, 1.0, 0.0]), np.full(3, np.inf)
    every = newton.ActiveSet(np.zeros(2, bool), np.zeros(2, bool), np.ones(3, bool), np.zeros(3, bool))
    lam0 = np.array([-0.1, -1.0, -1.0])
    tried = []
    solve = newton.solve

    def spy(*a, **k):
        tried.append(newton._key(a[8]))
        return solve(*a, **k)

    newton.solve = spy
    try:
        r = newton.solve_active_set(kkt, np.zeros(1), np.array([0.5, 2.0]), lam0, -inf, inf, lbg, ubg, every)
    finally:
        newton.solve = solve
    assert r.ok, r.reason
    np.testing.assert_allclose(r.x, [1.0, 1.0], atol=1e-14)
    np.testing.assert_allclose(r.lam_g, [-2.0, -2.0, 0.0], atol=1e-12)
    assert len(tried) == len(set(tried)) >= 3
