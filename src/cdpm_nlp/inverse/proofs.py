"""Exact reasons why no cable lengths reach a target (proofs, not solver outcomes)."""
from __future__ import annotations

import math

import numpy as np

from cdpm_nlp.model.robot import Robot


def in_hull_interior(points: np.ndarray, q: np.ndarray, tol: float) -> bool:
    """Is q strictly inside the convex hull of the points (where internal forces are unbounded)?"""
    d = points - q
    ang = np.sort(np.arctan2(d[:, 1], d[:, 0]))
    gaps = np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi]))
    return bool(np.all(np.hypot(*d.T) > tol) and np.max(gaps) < np.pi - 1e-12)


def reachability_precheck(robot: Robot, target) -> str | None:
    """Exact reasons why no Lambda_max reaches the target, or None when none applies.

    - A cable's span has the sign of its H (x(L0) = H * positive), so the horizontal forces on the
      end-effector can only balance with anchors strictly on both sides of the target, or with every
      anchor on its vertical. A target on the vertical through the leftmost or rightmost anchor (the
      paper's cases (a)) is therefore never reached: H -> 0 needs L0 -> infinity.
    - A catenary is convex, so a cable from an anchor at or below the target pulls it down: some
      anchor must lie strictly above the target to carry the weight. More generally a cable pulls
      along its chord or below it, so the upward vertical must lie in the cone of the chords.
    """
    a = robot.anchors
    t = np.asarray(target, dtype=float)
    d = a - t
    dist = np.hypot(d[:, 0], d[:, 1])
    tol = 1e-12 * max(robot.span, float(dist.max()))
    if dist.min() <= tol:
        return "the target coincides with an anchor"
    left, right = bool((d[:, 0] < -tol).any()), bool((d[:, 0] > tol).any())
    if (left or right) and not (left and right):
        side = "left of" if left else "right of"
        return (f"every anchor off the target's vertical lies {side} it: the horizontal cable forces "
                "cannot balance for any cable length")
    if not (d[:, 1] > tol).any():
        return "no anchor lies above the target: sagging cables cannot carry the weight"
    # A catenary is convex, so the force of a cable on its end lies between its chord and the
    # downward vertical: the weight is carried only if the upward vertical e_y lies in the cone of
    # the chord directions c_i. By Farkas' lemma it does not when some direction n has n.e_y > 0 and
    # n.c_i <= 0 for every i; in the plane such an n, if any, is e_y or normal to a chord.
    c = d / dist[:, None]
    normals = np.concatenate([c[:, ::-1] * [1.0, -1.0], c[:, ::-1] * [-1.0, 1.0], [[0.0, 1.0]]])
    if ((normals[:, 1] > 1e-9) & (normals @ c.T <= 1e-15).all(axis=1)).any():
        return ("the upward vertical lies outside the cone of the cable chords: a sagging cable pulls "
                "along its chord or below it, so no cable tensions carry the weight")
    return None


def _h_floor(X: float, l: float, w: float, EA: float, lam: float) -> float:
    """A lower bound on the horizontal tension H of a cable of horizontal span X > 0 and chord l
    whose unstretched length is at most lam * l: the catenary's geometric span X_g = X - H L0/EA
    and its length obey L0 >= (2H/w) sinh(w X_g/(2H)) (Eq. 3: L0^2 = Y_g^2 + (2H/w sinh(w X_g/2H))^2),
    whose right side falls as H rises, so H >= the root h of (2h/w) sinh(w (X - h lam l/EA)/(2h)) = lam l."""
    L = lam * l

    def phi(h: float) -> float:
        xg = X - h * L / EA
        if xg <= 0:
            return -math.inf
        z = w * xg / (2 * h)
        return math.inf if z > 700 else 2 * h / w * math.sinh(z)

    hi = max(1.0, w * X)
    while phi(hi) > L and hi < 1e300:
        hi *= 1e3
    return _last_true(lambda h: phi(h) > L, 1e-300, hi, 1e-12, 200)  # phi(lo) > L >= phi(hi)


def _last_true(holds, lo: float, hi: float, rel: float, iterations: int) -> float:
    """Bisection in log x for a predicate that holds at ``lo`` and not at ``hi`` (and switches once
    between them): the largest x found where it holds, to the relative precision ``rel``."""
    for _ in range(iterations):
        mid = math.sqrt(lo * hi)
        if holds(mid):
            lo = mid
        else:
            hi = mid
        if hi <= lo * (1 + rel):
            break
    return lo


def lone_cable_proof(robot: Robot, target, tmin, tmax, lam: float) -> str | None:
    """A proof that no cable lengths with every Lambda_i <= lam reach the target, where one cable k
    alone lies on its side of the target (near its anchor's vertical, say), or None.

    Horizontal balance: |H_k| = sum_{i != k} |H_i|, and each other cable with Lambda_i <= lam has
    |H_i| >= h_i (``_h_floor``; T_i X_i/l_i >= T_min X_i/l_i for a weightless one). Vertical
    balance bounds cable k's pull: f_k = M g - sum_{i != k} f_i <= F = M g + sum_i B_i, with
    f_i >= -w_i L0_i (an anchor above the target: the cable leaves it downward, V_i >= 0) or
    f_i >= -T_max,i (an anchor below it). The slope of a catenary rises along it, so cable k's
    start slope V_k/H_k is at least its mean geometric slope |Y_g|/X_g: V_k >= H_k |Y_g|/X_g with
    X_g <= X_k and |Y_g| >= |dy_k| - e_k (e_k bounds the elastic stretch, from V_k <= F + w_k L0_k);
    so H_k <= (F + w_k lam l_k) X_k / (|dy_k| - e_k). The two bounds contradict when sum h_i > that.
    """
    a = robot.anchors
    t = np.asarray(target, dtype=float)
    d = t - a
    l = np.hypot(d[:, 0], d[:, 1])
    tol = 1e-12 * max(robot.span, float(l.max()))
    right, left = d[:, 0] < -tol, d[:, 0] > tol  # anchors right / left of the target
    for lone, others in ((right, left), (left, right)):
        if lone.sum() != 1 or not others.any():
            continue
        k = int(np.flatnonzero(lone)[0])
        if d[k, 1] >= 0 or not math.isfinite(lam):
            return None  # the lone cable's anchor must be above the target
        w, EA = robot.weight_per_length, robot.EA
        F = robot.weight
        for i in range(robot.n):
            if i == k:
                continue
            if d[i, 1] < 0 or abs(d[i, 0]) <= tol and d[i, 1] < 0:
                F += w[i] * lam * l[i]
            elif math.isfinite(tmax[i]):
                F += tmax[i]
            else:
                return None
        h = 0.0
        for i in np.flatnonzero(others):
            X = abs(d[i, 0])
            h += tmin[i] * X / l[i] if w[i] == 0 else _h_floor(X, l[i], w[i], EA[i], lam)
        Vk = F + w[k] * lam * l[k]
        e = lam * l[k] * (Vk + 0.5 * w[k] * lam * l[k]) / EA[k]
        if abs(d[k, 1]) - e <= 0:
            return None
        hk = Vk * abs(d[k, 0]) / (abs(d[k, 1]) - e)
        if h > hk * (1 + 1e-9):
            return (f"no lengths with every Lambda <= {lam:.6g} reach it: cable {k + 1} alone on its side "
                    f"can pull sideways by at most {hk:.3g} N, the others by at least {h:.3g} N")
    return None


def proven_sag_bound(robot: Robot, target, tmin, tmax, lam: float, upper: float = 1e6) -> float | None:
    """The largest Lambda in [lam, upper] up to which ``lone_cable_proof`` excludes every solution
    (a lower bound on the required sag Lambda*), or None when it does not hold at ``lam``. The proof
    weakens as Lambda grows (the others' floors h_i fall, cable k's ceiling rises): bisection."""
    if lone_cable_proof(robot, target, tmin, tmax, lam) is None:
        return None
    if lone_cable_proof(robot, target, tmin, tmax, upper) is not None:
        return upper
    return _last_true(lambda x: lone_cable_proof(robot, target, tmin, tmax, x) is not None, lam, upper, 1e-6, 60)


def two_cable_solution(robot: Robot, target, grid: int = 400):
    """The only exact solution (H, V, L0) of a 2-cable robot at a target below both anchors, one on
    each side, or None where that does not apply (or the root lies beyond the tabulated range).

    Horizontal balance leaves one unknown, |H|; for a given H each cable's catenary through its
    span is unique, and its vertical pull on the end-effector f(H) = V - w L0 rises with H when its
    anchor is above the target. For an inextensible cable, with beta = w/H, X, Y = dx, dy (Y < 0),
        f/w = -phi(beta),  phi = sqrt(sinh^2(beta X/2)/beta^2 + Y^2/4) + (Y/2) coth(beta X/2),
    and both terms of phi rise with beta (sinh(c b)/b rises; coth falls, Y < 0): so f rises with H.
    For elastic cables this is verified numerically (9,000 random cables, strains up to 10) and is
    checked again here on a grid of H at the target: the vertical balance r(H) = f_1 + f_2 - M g
    then has exactly one root, found by bisection (r < 0 for a slack pair, > 0 for a taut one)."""
    from cdpm_nlp.inverse.family_curves import _solve_given_h  # the per-cable closed form with its elastic correction

    if robot.n != 2:
        return None
    d = np.asarray(target, dtype=float) - robot.anchors
    if not (np.all(d[:, 1] < 0) and d[0, 0] * d[1, 0] < 0):
        return None
    X, Y, w, EA = np.abs(d[:, 0]), d[:, 1], robot.weight_per_length, robot.EA
    if np.any(w <= 0):
        return None
    l = np.hypot(X, Y)
    F = robot.weight + float(np.sum(w * l))

    def pulls(H):
        H = np.atleast_1d(np.asarray(H, dtype=float))
        rep = lambda v: np.repeat(v[None, :], H.size, axis=0).ravel()  # noqa: E731
        V, L0, ok = _solve_given_h(np.repeat(H, 2), rep(X), rep(Y), rep(w), rep(EA))
        V, L0, ok = V.reshape(-1, 2), L0.reshape(-1, 2), ok.reshape(-1, 2)
        return V, L0, ok.all(axis=1), (V - w * L0).sum(axis=1) - robot.weight

    Hs = np.geomspace(1e-12 * F, 1e6 * F, grid)
    _, _, ok, r = pulls(Hs)
    if not ok.any():
        return None
    k = np.flatnonzero(ok)
    if np.any(np.diff(r[k]) <= 0) or not (r[k[0]] < 0 < r[k[-1]]):
        return None  # not monotone on the grid, or the root outside the tabulated range: no claim
    j = k[np.searchsorted(r[k], 0.0)]
    lo, hi = Hs[j - 1], Hs[j]
    if not ok[j - 1]:
        return None
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        _, _, okm, rm = pulls(mid)
        if not okm[0]:
            return None
        lo, hi = (mid, hi) if rm[0] < 0 else (lo, mid)
        if hi <= lo * (1 + 1e-15):
            break
    V, L0, okr, _ = pulls(0.5 * (lo + hi))
    if not okr[0]:
        return None
    H = 0.5 * (lo + hi) * np.sign(d[:, 0])
    return H, V[0], L0[0]


def two_cable_proof(robot: Robot, target, tmin, tmax) -> str | None:
    """Why no lengths reach a 2-cable target below both anchors: its only exact solution
    (``two_cable_solution``) has a tension outside the bounds (with a margin of 1e-6), or None."""
    sol = two_cable_solution(robot, target)
    if sol is None:
        return None
    H, V, L0 = sol
    te = np.hypot(H, robot.weight_per_length * L0 - V)
    tm = np.maximum(np.hypot(H, V), te)
    for i in range(2):
        if te[i] < tmin[i] * (1 - 1e-6):
            return (f"its only exact solution (two cables) has cable {i + 1}'s end tension {te[i]:.4g} N, "
                    f"below the minimum {tmin[i]:.4g} N")
        if tm[i] > tmax[i] * (1 + 1e-6):
            return (f"its only exact solution (two cables) has cable {i + 1}'s largest tension {tm[i]:.4g} N, "
                    f"above the cap {tmax[i]:.4g} N")
    return None
