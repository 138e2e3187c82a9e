"""Physics of one cable: the closed form of cable.py against Eq. (2) integrated numerically, limits
(weightless bar, inextensible catenary, vertical cable), symmetry, derivatives, energy, NumPy copy."""
import math
import warnings

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import IntegrationWarning, quad

from cdpm_nlp.statics import cable
from cdpm_nlp.model.robot import Cable, Robot
from cdpm_nlp.statics.verify import cable_ends

F = cable.functions()


def end_point(H, V, L0, w, EA):
    x, y = F["end_point"](H, V, L0, w, EA)
    return float(x), float(y)


def _quad(f, L0, points=None):
    with warnings.catch_warnings():  # a reference integral that quadpack doubts is no reference
        warnings.simplefilter("error", IntegrationWarning)
        val, _ = quad(f, 0.0, L0, epsabs=0.0, epsrel=1e-13, limit=500, points=points)
    return val


def quad_end_point(H, V, L0, w, EA):
    """Eq. (2) integrated numerically: dx/dS = H/EA + H/N, dy/dS = (wS-V)/EA + (wS-V)/N."""
    N = lambda S: math.hypot(H, w * S - V)  # noqa: E731
    # a kink (H = 0) or a sharp bend (small H) at the lowest point S = V/w: split there
    pts = [V / w] if w > 0 and 0 < V / w < L0 else None
    if H == 0:
        dx = lambda S: 0.0  # noqa: E731
        dy = lambda S: (w * S - V) / EA + math.copysign(1.0, w * S - V)  # noqa: E731
    else:
        dx = lambda S: H / EA + H / N(S)  # noqa: E731
        dy = lambda S: (w * S - V) / EA + (w * S - V) / N(S)  # noqa: E731
    return _quad(dx, L0, pts), _quad(dy, L0, pts)


# (H, V, L0, w, EA): every regime the closed form must cover
REGIMES = {
    "H>0": (2.0, 1.5, 1.2, 0.5, 500.0),
    "H<0": (-2.0, 1.5, 1.2, 0.5, 500.0),
    "H>0 rising from anchor": (1.3, -0.7, 1.1, 0.4, 250.0),
    "H=0 hanging (V>wL0)": (0.0, 2.0, 1.5, 0.5, 300.0),
    "H=0 anchor below (V<0)": (0.0, -1.0, 1.5, 0.5, 300.0),
    "lowest point inside, H>0": (0.3, 0.4, 2.0, 0.5, 400.0),
    "lowest point inside, H<0": (-0.3, 0.6, 2.0, 0.5, 400.0),
    "lowest point inside, small H": (1e-3, 0.4, 2.0, 0.5, 400.0),
    "lowest point inside, H = -1e-4 w L0": (-1e-4, 0.25, 2.0, 0.5, 40.0),

    "taut, nearly straight": (1e4, 10.0, 1.0, 0.01, 1e6),
    "taut, z just below series switch": (100.0 * 0.3 * (1 + 1e-3), 0.0, 1.0, 0.3, 1e4),
    "taut, z just above series switch": (100.0 * 0.3 * (1 - 1e-3), 0.0, 1.0, 0.3, 1e4),
    "w tiny": (3.0, 1.0, 1.0, 1e-12, 100.0),
    "w tiny, H<0": (-3.0, -1.0, 1.0, 1e-12, 100.0),
    "w = 0": (3.0, 1.0, 1.0, 0.0, 100.0),
    "w = 0, H<0, V<0": (-3.0, -1.0, 2.5, 0.0, 100.0),
    "w = 0, H = 0": (0.0, 4.0, 1.0, 0.0, 100.0),
    "very stiff": (1.0, 0.5, 1.0, 0.2, 1e12),
    "soft": (1.0, 0.5, 1.0, 0.2, 2.0),
}


@pytest.mark.parametrize("params", REGIMES.values(), ids=REGIMES.keys())
@pytest.mark.parametrize("frac", [0.3, 1.0])
def test_closed_form_matches_quadrature_of_eq2(params, frac):
    H, V, L0, w, EA = params
    S = frac * L0  # the end point at S < L0 is the closed form with L0 -> S
    got = np.array(end_point(H, V, S, w, EA))
    ref = np.array(quad_end_point(H, V, S, w, EA))
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12 * S)


def paper_eq3(H, V, L0, w, EA):
    """The paper's printed Eq. (3), in dimensional form (alpha, not |alpha|, inside asinh)."""
    x = H * L0 / EA + H / w * (math.asinh((w * L0 - V) / H) + math.asinh(V / H))
    y = (w * L0**2 / 2 - V * L0) / EA + (math.hypot(H, w * L0 - V) - math.hypot(H, V)) / w
    return x, y


PAPER_CASES = [(2.0, 1.5, 1.2, 0.5, 500.0), (0.3, 0.4, 2.0, 0.5, 400.0), (1.3, -0.7, 1.1, 0.4, 250.0)]


@pytest.mark.parametrize("H, V, L0, w, EA", PAPER_CASES)
def test_paper_eq3_right_for_positive_H(H, V, L0, w, EA):
    np.testing.assert_allclose(paper_eq3(H, V, L0, w, EA), end_point(H, V, L0, w, EA), rtol=1e-11)


@pytest.mark.parametrize("H, V, L0, w, EA", PAPER_CASES)
def test_paper_eq3_mirrors_catenary_for_negative_H(H, V, L0, w, EA):
    """Documented error of the paper: for H < 0 its Eq. (3) puts the catenary on the wrong side."""
    H = -H
    xp, yp = paper_eq3(H, V, L0, w, EA)
    x, y = end_point(H, V, L0, w, EA)
    xq, _ = quad_end_point(H, V, L0, w, EA)
    assert x < 0 and xq < 0  # the cable runs toward -x
    assert xp > 0  # the printed formula sends it toward +x
    assert abs(xp - xq) > 0.1 * L0
    elastic = H * L0 / EA
    np.testing.assert_allclose(xp - elastic, -(x - elastic), rtol=1e-11)  # catenary part mirrored
    np.testing.assert_allclose(yp, y, rtol=1e-11)  # y depends on H^2 only: right


@pytest.mark.parametrize("H, V, L0, EA", [(3.0, 4.0, 1.0, 100.0), (-3.0, 4.0, 2.0, 10.0), (0.5, -2.0, 0.7, 1e3),
                                          (0.0, 2.0, 1.0, 50.0), (-2.0, 0.0, 1.5, 5.0)])
def test_weightless_cable_is_a_straight_elastic_bar(H, V, L0, EA):
    x, y = end_point(H, V, L0, 0.0, EA)
    N = math.hypot(H, V)
    assert math.hypot(x, y) == pytest.approx(L0 * (1 + N / EA), rel=1e-14)
    np.testing.assert_allclose(np.array([x, y]) / math.hypot(x, y), np.array([H, -V]) / N, rtol=1e-14, atol=1e-15)
    ta, te = F["tensions"](H, V, L0, 0.0, EA)
    assert float(ta) == pytest.approx(N, rel=1e-15) and float(te) == pytest.approx(N, rel=1e-15)


@pytest.mark.parametrize("H, V, L0, w", [(1.0, 0.5, 1.0, 0.2), (0.3, 0.4, 2.0, 0.5), (2.0, 3.0, 1.5, 1.0),
                                         (0.05, -0.2, 1.0, 0.3), (5.0, 1.0, 3.0, 0.01)])
def test_very_stiff_cable_is_the_inextensible_catenary(H, V, L0, w):
    x, y = end_point(H, V, L0, w, 1e12)
    xi = H / w * (math.asinh((w * L0 - V) / H) + math.asinh(V / H))
    yi = (math.hypot(H, w * L0 - V) - math.hypot(H, V)) / w
    np.testing.assert_allclose([x, y], [xi, yi], rtol=1e-9, atol=1e-12 * L0)


@pytest.mark.parametrize("T_end, L0, w, EA", [(1.0, 1.5, 0.5, 300.0), (1e-3, 2.0, 0.1, 5.0), (20.0, 0.3, 3.0, 1e4)])
def test_vertical_hanging_cable(T_end, L0, w, EA):
    V = T_end + w * L0
    x, y = end_point(0.0, V, L0, w, EA)
    stretch = (T_end * L0 + w * L0**2 / 2) / EA
    assert x == 0.0
    assert y == pytest.approx(-L0 - stretch, rel=1e-14)
    ta, te = (float(t) for t in F["tensions"](0.0, V, L0, w, EA))
    assert ta == pytest.approx(V, rel=1e-15) and te == pytest.approx(T_end, rel=1e-15)
    assert float(F["stretched_length"](0.0, V, L0, w, EA)) == pytest.approx(-y, rel=1e-14)


@pytest.mark.parametrize("params", REGIMES.values(), ids=REGIMES.keys())
def test_mirror_symmetry(params):
    H, V, L0, w, EA = params
    x, y = end_point(H, V, L0, w, EA)
    xm, ym = end_point(-H, V, L0, w, EA)
    assert xm == -x and ym == y  # x is H times a function of H^2: exact in floating point
    assert end_point(-H, V, L0, w, EA) != end_point(H, V, L0, w, EA) or H == 0


# -- derivatives ------------------------------------------------------------------------------------

_H, _V, _L0, _w, _EA = (ca.SX.sym(s) for s in ("H", "V", "L0", "w", "EA"))
_X, _Y = cable.end_point(_H, _V, _L0, _w, _EA)
_Z = ca.vertcat(_H, _V, _L0)
_JAC = ca.Function("xy_jacobian", [_H, _V, _L0, _w, _EA], [ca.jacobian(ca.vertcat(_X, _Y), _Z)])
_HX, _GX = ca.hessian(_X, _Z)
_HESS_X = ca.Function("x_hessian", [_H, _V, _L0, _w, _EA], [_HX, _GX])
_PI = cable.complementary_energy(_H, _V, _L0, _w, _EA)
_HV = ca.vertcat(_H, _V)
_HPI, _GPI = ca.hessian(_PI, _HV)
_ENERGY = ca.Function("energy", [_H, _V, _L0, _w, _EA], [_PI, _GPI, _HPI])

# (H, V, L0, w, EA, FD steps in (H, V, L0)): the H step is small against |H| where the cable bends
# sharply (small |H|, lowest point inside the span); across H = 0 a hanging cable is smooth
DERIV_POINTS = {
    "H=0 hanging": (0.0, 2.0, 1.5, 0.5, 300.0, (1e-5, 1e-5, 1e-6)),
    "H=0 anchor below": (0.0, -1.0, 1.5, 0.5, 300.0, (1e-5, 1e-5, 1e-6)),
    "H=1e-7 hanging": (1e-7, 2.0, 1.5, 0.5, 300.0, (1e-5, 1e-5, 1e-6)),
    "H=-1e-7 hanging": (-1e-7, 2.0, 1.5, 0.5, 300.0, (1e-5, 1e-5, 1e-6)),
    "H>0": (2.0, 1.5, 1.2, 0.5, 500.0, (1e-5, 1e-5, 1e-6)),
    "H<0, lowest point inside": (-0.3, 0.6, 2.0, 0.5, 400.0, (1e-5, 1e-5, 1e-6)),
    "small H, lowest point inside": (1e-3, 0.4, 2.0, 0.5, 400.0, (1e-7, 1e-6, 1e-6)),
    "taut": (1e3, 10.0, 1.0, 0.01, 1e6, (1e-2, 1e-3, 1e-4)),
    "w=0": (3.0, 1.0, 1.0, 0.0, 100.0, (1e-5, 1e-5, 1e-6)),
}


_FLEX_IDS = ["H=0 hanging", "H=0 anchor below", "H>0", "H<0, lowest point inside", "w=0"]


def _central(f, z, steps):
    cols = []
    for k, h in enumerate(steps):
        e = np.zeros(len(z))
        e[k] = h
        cols.append((np.asarray(f(z + e)) - np.asarray(f(z - e))) / (2 * h))
    return np.column_stack(cols)


@pytest.mark.parametrize("p", DERIV_POINTS.values(), ids=DERIV_POINTS.keys())
def test_jacobian_matches_finite_differences(p):
    H, V, L0, w, EA, steps = p
    J = np.asarray(_JAC(H, V, L0, w, EA))
    assert np.all(np.isfinite(J))
    fd = _central(lambda z: end_point(z[0], z[1], z[2], w, EA), np.array([H, V, L0]), steps)
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-8 * np.max(np.abs(J)))
    # the flexibility Function is the (H, V) block of the same Jacobian
    np.testing.assert_allclose(np.asarray(F["flexibility"](H, V, L0, w, EA)), J[:, :2], rtol=1e-14, atol=0)


@pytest.mark.parametrize("p", [DERIV_POINTS[k] for k in _FLEX_IDS], ids=_FLEX_IDS)
def test_flexibility_matches_differentiated_eq2(p):
    """d(x, y)/d(H, V) from differentiating Eq. (2) under the integral sign, integrated numerically."""
    H, V, L0, w, EA, _ = p
    N = lambda S: math.hypot(H, w * S - V)  # noqa: E731
    u = lambda S: w * S - V  # noqa: E731
    pts = [V / w] if w > 0 and 0 < V / w < L0 else None
    ref = np.array([
        [_quad(lambda S: 1 / EA + u(S) ** 2 / N(S) ** 3, L0, pts), _quad(lambda S: H * u(S) / N(S) ** 3, L0, pts)],
        [_quad(lambda S: -H * u(S) / N(S) ** 3, L0, pts), _quad(lambda S: -1 / EA - H**2 / N(S) ** 3, L0, pts)],
    ])
    np.testing.assert_allclose(np.asarray(F["flexibility"](H, V, L0, w, EA)), ref, rtol=1e-9, atol=1e-13)


@pytest.mark.parametrize("p", DERIV_POINTS.values(), ids=DERIV_POINTS.keys())
def test_hessian_of_x_matches_finite_differences(p):
    H, V, L0, w, EA, steps = p
    Hx, gx = (np.asarray(v, dtype=float) for v in _HESS_X(H, V, L0, w, EA))
    assert np.all(np.isfinite(Hx)) and np.all(np.isfinite(gx))
    np.testing.assert_allclose(Hx, Hx.T, rtol=1e-12, atol=1e-14 * np.max(np.abs(Hx)))
    grad = lambda z: np.asarray(_HESS_X(z[0], z[1], z[2], w, EA)[1]).ravel()  # noqa: E731
    fd = _central(grad, np.array([H, V, L0]), steps)
    # rounding floor of a central difference of the gradient, per column
    floor = 100 * np.finfo(float).eps * np.max(np.abs(gx)) / np.asarray(steps)
    assert np.all(np.abs(Hx - fd) <= 1e-5 * np.abs(fd) + 1e-7 * np.max(np.abs(Hx)) + floor[None, :])


def test_hanging_cable_derivatives_at_H0_are_the_limits_from_both_sides():
    H, V, L0, w, EA = 0.0, 2.0, 1.5, 0.5, 300.0
    J0 = np.asarray(_JAC(H, V, L0, w, EA))
    Hx0 = np.asarray(_HESS_X(H, V, L0, w, EA)[0])
    for h in (1e-9, -1e-9):  # entries odd in H are O(h): compare with an absolute tolerance
        np.testing.assert_allclose(np.asarray(_JAC(h, V, L0, w, EA)), J0, rtol=1e-8, atol=1e-8)
        np.testing.assert_allclose(np.asarray(_HESS_X(h, V, L0, w, EA)[0]), Hx0, rtol=1e-6, atol=1e-8)
    # x is odd in H: d2x/dH2 = 0 and dx/dH = L0/EA + (1/w) ln(V / (V - w L0)) at H = 0
    assert Hx0[0, 0] == pytest.approx(0.0, abs=1e-12)
    assert J0[0, 0] == pytest.approx(L0 / EA + math.log(V / (V - w * L0)) / w, rel=1e-13)


# -- complementary energy ---------------------------------------------------------------------------

ENERGY_POINTS = [p[:5] for p in DERIV_POINTS.values()]


@pytest.mark.parametrize("H, V, L0, w, EA", ENERGY_POINTS)
def test_energy_gradient_is_end_point(H, V, L0, w, EA):
    _, g, _ = _ENERGY(H, V, L0, w, EA)
    x, y = end_point(H, V, L0, w, EA)
    np.testing.assert_allclose(np.asarray(g).ravel(), [x, -y], rtol=1e-12, atol=1e-14 * L0)
    energy = lambda z: float(_ENERGY(z[0], z[1], L0, w, EA)[0])  # noqa: E731
    hH = 1e-7 if 0 < abs(H) < 1e-2 else 1e-4
    fd = _central(lambda z: [energy(z)], np.array([H, V]), [hH, 1e-4]).ravel()
    np.testing.assert_allclose(fd, [x, -y], rtol=1e-6, atol=1e-9 * L0)


def _random_points(rng, n):
    pts = []
    while len(pts) < n:
        w = rng.uniform(0.0, 1.0)
        L0 = rng.uniform(0.1, 3.0)
        EA = 10 ** rng.uniform(0.5, 6)
        H = rng.uniform(-5, 5)
        V = rng.uniform(-3, 3 + w * L0)
        if abs(H) < 1e-3:  # keep away from the folded vertical cable (H = 0, V/w inside the span)
            continue
        pts.append((H, V, L0, w, EA))
    return pts


RNG_POINTS = _random_points(np.random.default_rng(7), 40) + [
    (0.0, 2.0, 1.5, 0.5, 300.0), (0.0, -1.0, 1.5, 0.5, 300.0), (0.0, 1.0, 1.0, 0.0, 10.0)]


@pytest.mark.parametrize("H, V, L0, w, EA", RNG_POINTS)
def test_energy_hessian_positive_definite(H, V, L0, w, EA):
    """Pi* is strictly convex: its Hessian is the cable's flexibility, >= (L0/EA) I."""
    _, _, Hs = _ENERGY(H, V, L0, w, EA)
    Hs = np.asarray(Hs)
    assert np.all(np.isfinite(Hs))
    np.testing.assert_allclose(Hs, Hs.T, rtol=1e-12, atol=1e-15)
    eig = np.linalg.eigvalsh(Hs)
    assert eig.min() >= (L0 / EA) * (1 - 1e-9)
    # it is the flexibility with the y row sign-flipped: d(x, -y)/d(H, V)
    J = np.asarray(F["flexibility"](H, V, L0, w, EA))
    np.testing.assert_allclose(Hs, np.diag([1.0, -1.0]) @ J, rtol=1e-10, atol=1e-14)


# -- stretched length -------------------------------------------------------------------------------

@pytest.mark.parametrize("params", REGIMES.values(), ids=REGIMES.keys())
def test_stretched_length_matches_quadrature(params):
    H, V, L0, w, EA = params
    pts = [V / w] if w > 0 and 0 < V / w < L0 else None
    ref = _quad(lambda S: 1.0 + math.hypot(H, w * S - V) / EA, L0, pts)
    L = float(F["stretched_length"](H, V, L0, w, EA))
    assert L == pytest.approx(ref, rel=1e-12)
    x, y = end_point(H, V, L0, w, EA)
    assert L >= math.hypot(x, y) * (1 - 1e-15)
    assert L >= L0


@pytest.mark.parametrize("H, V, L0, w, EA", RNG_POINTS)
def test_stretched_length_at_least_chord(H, V, L0, w, EA):
    x, y = end_point(H, V, L0, w, EA)
    assert float(F["stretched_length"](H, V, L0, w, EA)) >= math.hypot(x, y) * (1 - 1e-15)


# -- NumPy copy -------------------------------------------------------------------------------------

def test_numpy_cable_ends_matches_casadi():
    rng = np.random.default_rng(2024)
    pts = _random_points(rng, 300) + [(0.0, 2.0, 1.5, 0.5, 300.0), (0.0, -1.0, 1.5, 0.5, 300.0),
                                      (3.0, 1.0, 1.0, 0.0, 100.0), (3.0, 1.0, 1.0, 1e-12, 100.0),
                                      (1e4, 10.0, 1.0, 0.01, 1e6)]
    # huge values and tiny ones: the series branch of asinhc on both sides
    pts += [(100.0 * 0.3 * (1 + s), 0.0, 1.0, 0.3, 1e4) for s in (-1e-3, -1e-9, 1e-9, 1e-3)]
    for H, V, L0, w, EA in pts:
        # gravity 1 so that w = mass_per_length exactly; the measured cable is anchored at the origin
        robot = Robot((Cable((0.0, 0.0), EA, w), Cable((1.0, 0.0), 1.0, 0.0)), 1.0, gravity=1.0)
        ends = cable_ends(robot, [H, 1.0], [V, 1.0], [L0, 1.0])
        x, y = end_point(H, V, L0, w, EA)
        np.testing.assert_allclose(ends[0], [x, y], rtol=1e-13, atol=1e-300, err_msg=str((H, V, L0, w, EA)))


@pytest.mark.parametrize("H", [-1e-6, 1e-8, -1e-9, 1e-12, -1e-15])
@pytest.mark.parametrize("V", [0.25, 0.6])
def test_tiny_H_with_lowest_point_inside_the_span(H, V):
    """Q = H^2 + ab + Na Nb cancels when ab < 0 (quadrature cannot resolve the peak of H/N there);
    both asinh arguments of the textbook form are positive then, so it is an accurate reference."""
    L0, w, EA = 2.0, 0.5, 40.0
    a, b = -V, w * L0 - V
    assert a < 0 < b
    x_ref = H * L0 / EA + H / w * (math.asinh(b / abs(H)) + math.asinh(-a / abs(H)))
    y_ref = (w * L0**2 / 2 - V * L0) / EA + (math.hypot(H, b) - math.hypot(H, a)) / w
    x, y = end_point(H, V, L0, w, EA)
    assert x == pytest.approx(x_ref, rel=1e-12)
    assert y == pytest.approx(y_ref, rel=1e-12, abs=1e-15)
    robot = Robot((Cable((0.0, 0.0), EA, w / 9.81), Cable((1.0, 0.0), EA, w / 9.81)), 1.0)
    xn = cable_ends(robot, [H, H], [V, V], [L0, L0])[0, 0]
    assert xn == pytest.approx(x_ref, rel=1e-12)


# ------------------------------------------------------------------ the spatial form (vector H)
_hx, _hy, _V, _L0, _w, _EA = (ca.SX.sym(s) for s in ("hx", "hy", "V", "L0", "w", "EA"))
_XYZ = ca.vertcat(*cable.end_point_spatial(_hx, _hy, _V, _L0, _w, _EA))
SPATIAL = ca.Function("spatial", [_hx, _hy, _V, _L0, _w, _EA], [_XYZ, ca.jacobian(_XYZ, ca.vertcat(_hx, _hy))])


@pytest.mark.parametrize("params", REGIMES.values(), ids=REGIMES.keys())
def test_spatial_form_in_a_vertical_plane_is_the_planar_one(params):
    """h = (H, 0) gives the planar (x, 0, y) bit for bit; h = H (cos phi, sin phi) rotates the
    horizontal offset by phi and leaves the vertical one alone."""
    H, V, L0, w, EA = params
    x, y = end_point(H, V, L0, w, EA)
    p = np.asarray(SPATIAL(H, 0.0, V, L0, w, EA)[0]).ravel()
    assert p[0] == x and p[1] == 0.0 and p[2] == y
    for phi in (0.3, 2.0, -2.7):
        q = np.asarray(SPATIAL(H * math.cos(phi), H * math.sin(phi), V, L0, w, EA)[0]).ravel()
        assert np.allclose(q[:2], x * np.array([math.cos(phi), math.sin(phi)]), rtol=1e-12, atol=1e-14 * L0)
        assert q[2] == pytest.approx(y, rel=1e-12, abs=1e-14 * L0)


@pytest.mark.parametrize("V,L0,w,EA", [(5.0, 1.5, 2.0, 300.0), (30.0, 10.0, 0.5, 1e5), (-2.0, 1.0, 0.8, 50.0)])
def test_spatial_form_is_smooth_through_a_vertical_cable(V, L0, w, EA):
    """At h = 0 the Jacobian in h is c I, c the horizontal compliance of the vertical cable,
    integral of (1/EA + 1/N(S)) dS with N = |w S - V| (hanging from, or standing on, its anchor);
    central differences across h = 0 agree with it from every direction."""
    c = _quad(lambda S: 1.0 / EA + 1.0 / abs(w * S - V), L0)
    J = np.asarray(SPATIAL(0.0, 0.0, V, L0, w, EA)[1])
    assert np.allclose(J[:2], c * np.eye(2), rtol=1e-10)
    assert np.allclose(J[2], 0.0, atol=1e-12)
    e = 1e-6 * abs(V)
    for phi in (0.0, 0.7, 2.5):
        u = np.array([math.cos(phi), math.sin(phi)])
        fp = np.asarray(SPATIAL(*(e * u), V, L0, w, EA)[0]).ravel()
        fm = np.asarray(SPATIAL(*(-e * u), V, L0, w, EA)[0]).ravel()
        assert np.allclose((fp - fm)[:2] / (2 * e), c * u, rtol=1e-6)


def test_numpy_spatial_offsets_match_casadi_and_the_planar_ones():
    """The independent NumPy form (verify.spatial_end_offsets) against the CasADi one, over every
    regime rotated about the vertical, and on h = (H, 0) against verify.end_offsets bit for bit."""
    from cdpm_nlp.statics.verify import end_offsets, spatial_end_offsets

    for H, V, L0, w, EA in REGIMES.values():
        planar = end_offsets(H, V, L0, w, EA)[0]
        flat = spatial_end_offsets(H, 0.0, V, L0, w, EA)[0]
        assert flat[0] == planar[0] and flat[1] == 0.0 and flat[2] == planar[1]
        for phi in (0.4, 1.9, -2.2):
            hx, hy = H * math.cos(phi), H * math.sin(phi)
            got = spatial_end_offsets(hx, hy, V, L0, w, EA)[0]
            ref = np.asarray(SPATIAL(hx, hy, V, L0, w, EA)[0]).ravel()
            assert np.allclose(got, ref, rtol=1e-12, atol=1e-13 * L0)
