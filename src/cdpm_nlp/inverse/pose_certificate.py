"""Exact unreachability at a pose with tension caps: no lengths balance the platform, certified by
a separating direction checked exactly.

Each cable pulls its attachment point along the cable's end tangent, in its vertical plane, toward
its anchor horizontally and no higher than its chord (the profile is convex: see ``inverse.pose_proofs``),
with at most its cap T_i. So its pull is f_i = s_i e_i + v_i e_z with (s_i, v_i) in the polygon

    C_i = {0 <= s <= T_i,  -T_i <= v <= min(c_i s, T_i)}      (c_i: the chord's slope; e_i the unit
                                                              horizontal direction to the anchor)

(a relaxation: |f_i| <= T_i implies it), cut by the convex hull of the pulls of at least the
minimum end tension. With a sag bound Lambda_i <= Lambda_max the pull is also confined to a strip
c_i s - lo_i <= v <= c_i s - hi_i below the chord, set by the cable's weight (``strip``): for a
light cable held well above its weight, a strip far narrower than the weight. The platform is balanced only if the wrench b of its
weight (forces, and moments about the centre of mass for a rigid platform) lies in the sum of the
sets A_i C_i, A_i the wrench of a unit pull. That sum is convex. When b lies outside it, a
direction y with y.b > sum_i max_{C_i} y.A_i(s, v) proves it, and each maximum is exact: a linear
function's maximum over a polygon, at one of its vertices. The direction comes from the least-squares
projection of b onto the sum (IPOPT on a small convex QP), but only the exact check decides.
"""
from __future__ import annotations

import math
import threading
from functools import lru_cache

import casadi as ca
import numpy as np

from cdpm_nlp.model.robot import Robot
from cdpm_nlp.statics.verify import cable_ends, wrench
from cdpm_nlp.direct.pose import cables_alone, scales

MARGIN = 1e-9


def _wrench_columns(robot: Robot, P: np.ndarray, angles) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(E, Z, slope): the wrench of a unit horizontal pull toward each anchor, of a unit vertical
    pull, (dof x n each), and each chord's slope (nan for a vertical cable)."""
    d = robot.anchors - P
    rho = np.linalg.norm(d[:, :-1], axis=1)
    vertical = rho <= 1e-12 * robot.span
    e = np.zeros_like(d)
    e[~vertical, :-1] = d[~vertical, :-1] / rho[~vertical, None]
    z = np.zeros_like(d)
    z[:, -1] = 1.0
    slope = np.where(vertical, np.nan, d[:, -1] / np.where(vertical, 1.0, rho))
    return wrench(robot, angles, e), wrench(robot, angles, z), slope


def _far_crossing(c: float, d: float, t: float) -> np.ndarray:
    """The crossing with s >= 0 of the line v = c s - d (|d| < t) and the circle of radius t."""
    k = 1.0 + c * c
    s1 = (c * d + math.sqrt(max(k * t * t - d * d, 0.0))) / k
    return np.array([s1, c * s1 - d])


def _halfplanes(T: float, c: float, tmin: float, lo: float = np.inf, hi: float = 0.0) -> list[tuple[float, float, float]]:
    """Cable i's relaxed set of pulls (s, v) as half-planes a s + b v <= k: 0 <= s <= T,
    -T <= v <= T, and the strip c s - lo <= v <= c s - hi below the chord (c its slope; lo = inf,
    hi = 0 without a sag bound: the cone of chords); with a minimum end tension, the far side of
    the line through the points at distance tmin on the set's two near edges (the convex hull of
    the pulls of magnitude >= tmin: the set less the disk of radius tmin, whose near part is a
    polygon with every vertex in that disk)."""
    out = [(-1.0, 0.0, 0.0), (1.0, 0.0, T), (0.0, -1.0, T), (0.0, 1.0, T), (-c, 1.0, -hi)]
    if np.isfinite(lo):
        out.append((c, -1.0, lo))
    if tmin > 0 and hi < tmin:
        p2 = _far_crossing(c, hi, tmin)
        p1 = _far_crossing(c, lo, tmin) if lo < tmin else np.array([0.0, -tmin])  # else on the straight-down edge
        if np.linalg.norm(p2 - p1) > 1e-6 * tmin:
            nrm = np.array([p2[1] - p1[1], p1[0] - p2[0]])  # normal of the line p1-p2
        else:  # a thin strip: the pulls lie along the chord's direction
            nrm = np.array([1.0, c]) / math.sqrt(1.0 + c * c)
        if nrm @ (p1 + p2) < 0:
            nrm = -nrm
        off = min(float(nrm @ p1), float(nrm @ p2))
        out.append((-nrm[0], -nrm[1], -off))  # nrm . x >= off
    return out


def strip(robot: Robot, P: np.ndarray, tmax: np.ndarray, tmin: np.ndarray, lambda_max: float):
    """(lo, hi) [N] per cable: its pull's vertical component v lies in [c s - lo, c s - hi].

    Along a cable from its attachment point (arclength S of the unstretched cable), the tangent's
    slope is u(S) = (v + w S) / H (the weight hung below S; H = s the horizontal pull), and the
    chord's slope c is u's mean weighted by cos(psi) d(sigma)/dS = H/T(S) + H/EA > 0. So
    c = (v + w L0 m) / H with m the weighted mean of S/L0, and m in [1/(1 + sqrt q), sqrt q/(1 + sqrt q)]
    when the weights vary by at most the factor q (the extremes put the largest weight on one end
    of the cable). T(S) varies by at most w L0 along the cable, and T >= tmin at the attachment,
    so q <= tmin / (tmin - w L0) when w L0 < tmin. With L0 <= Lambda_max l and, the stretched
    cable being no shorter than its chord, L0 >= l / (1 + tmax/EA):
    lo = w Lambda_max l sqrt q/(1 + sqrt q), hi = w l / (1 + tmax/EA) / (1 + sqrt q); without a sag bound
    or a useful floor, lo = w Lambda_max l (or inf), hi = 0."""
    l = np.linalg.norm(P - robot.anchors, axis=1)
    w = robot.weight_per_length
    n = robot.n
    lo, hi = np.full(n, np.inf), np.zeros(n)
    if not math.isfinite(lambda_max):
        return lo, hi
    top = w * lambda_max * l
    low = w * l / (1.0 + tmax / robot.EA)
    for i in range(n):
        if tmin[i] > top[i]:
            rq = math.sqrt(tmin[i] / (tmin[i] - top[i]))
            lo[i], hi[i] = top[i] * rq / (1.0 + rq), low[i] / (1.0 + rq)
        else:
            lo[i] = top[i]
    return lo, hi


def _polygon_max(gs: float, gv: float, T: float, c: float, tmin: float, lo: float = np.inf, hi: float = 0.0) -> float:
    """max of gs s + gv v over the cable's relaxed set (s = 0, |v| <= T for a vertical cable)."""
    if np.isnan(c):
        return abs(gv) * T
    hp = _halfplanes(T, c, tmin, lo, hi)
    best = -np.inf
    for i in range(len(hp)):
        for j in range(i):
            M = np.array([hp[i][:2], hp[j][:2]])
            if abs(np.linalg.det(M)) < 1e-14:
                continue
            x = np.linalg.solve(M, [hp[i][2], hp[j][2]])
            if all(a * x[0] + b * x[1] <= k + 1e-12 * max(T, 1.0) for a, b, k in hp):
                best = max(best, gs * x[0] + gv * x[1])
    return best


@lru_cache(maxsize=None)
def _projection(rows: int, n: int, _thread: int) -> ca.Function:
    """min |E s + Z v - b|^2 over the polygons, scaled (b and T over the weight)."""
    s, v = ca.SX.sym("s", n), ca.SX.sym("v", n)
    E, Z, b = ca.SX.sym("E", rows, n), ca.SX.sym("Z", rows, n), ca.SX.sym("b", rows)
    c, na, nb = ca.SX.sym("c", n), ca.SX.sym("na", n), ca.SX.sym("nb", n)
    res = ca.mtimes(E, s) + ca.mtimes(Z, v) - b
    # v - c s <= -hi; >= k (the minimum tension's cut); c s - v <= lo (``strip``)
    g = ca.vertcat(v - c * s, na * s + nb * v, c * s - v)
    return ca.nlpsol(f"body_certificate_{rows}_{n}", "ipopt",
                     {"x": ca.vertcat(s, v), "p": ca.vertcat(ca.vec(E), ca.vec(Z), b, c, na, nb),
                      "f": ca.sumsqr(res), "g": g},
                     {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.tol": 1e-12,
                      "ipopt.max_iter": 200, "error_on_fail": False})


def capped_cone_proof(robot: Robot, position, angles, tmax: np.ndarray, tmin: np.ndarray | None = None,
                      lambda_max: float = math.inf) -> str | None:
    """A reason no lengths hold the platform at this pose within the caps ``tmax`` and the minimum
    end tensions ``tmin`` [N], with every aspect ratio at most ``lambda_max`` (inf: any), or None."""
    T = np.asarray(tmax, dtype=float)
    tmin = np.zeros(robot.n) if tmin is None else np.asarray(tmin, dtype=float)
    if not np.all(np.isfinite(T)):
        return None
    ang = np.zeros(robot.n_angles) if angles is None else np.asarray(angles, dtype=float)
    P = robot.attachment_world(position, ang)
    E, Z, slope = _wrench_columns(robot, P, ang)
    W = robot.weight
    b = np.zeros(E.shape[0])
    b[robot.dim - 1] = 1.0
    Ts = T / W
    n = robot.n
    vertical = np.isnan(slope)
    c = np.where(vertical, 0.0, slope)
    lbx = np.concatenate([np.zeros(n), -Ts])
    ubx = np.concatenate([np.where(vertical, 0.0, Ts), Ts])
    na, nb, lbk = np.zeros(n), np.zeros(n), np.full(n, -np.inf)
    tms = tmin / W
    lo, hi = strip(robot, P, T, tmin, lambda_max)
    lo, hi = np.where(vertical, np.inf, lo / W), np.where(vertical, 0.0, hi / W)
    for i in range(n):
        if not vertical[i] and tms[i] > hi[i]:
            a_, b_, k_ = _halfplanes(Ts[i], c[i], tms[i], lo[i], hi[i])[-1]
            na[i], nb[i], lbk[i] = -a_, -b_, -k_
    lbg = np.concatenate([np.full(n, -np.inf), lbk, np.full(n, -np.inf)])
    solver = _projection(E.shape[0], n, threading.get_ident())
    ubg = np.concatenate([np.where(vertical, np.inf, -hi), np.full(n, np.inf), lo])
    sol = solver(x0=np.zeros(2 * n), p=np.concatenate([E.ravel(order="F"), Z.ravel(order="F"), b, c, na, nb]),
                 lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    x = np.array(sol["x"]).ravel()
    y = b - E @ x[:n] - Z @ x[n:]
    if not np.all(np.isfinite(y)) or np.linalg.norm(y) <= 1e-7:
        return None
    gs, gv = y @ E, y @ Z
    support = sum(_polygon_max(gs[i], gv[i], Ts[i], slope[i], tms[i], lo[i], hi[i]) for i in range(n))
    gap = float(y @ b - support)
    if gap > MARGIN * np.linalg.norm(y) * (1.0 + float(np.sum(Ts))):
        what = "forces and moments" if robot.rigid else "forces"
        band = "" if not math.isfinite(lambda_max) else (
            f", and with every Lambda <= {lambda_max:g} within a strip below it set by the cable's weight")
        return (f"no cable pulls within their tension bounds balance the platform's {what} at this pose "
                f"(each pull at most its cap and no higher than its chord{band}; separating certificate, gap "
                f"{gap:.3g} of the weight)")
    return None


def fixed_cable_proof(robot: Robot, position, angles, fixed, tmin: np.ndarray, tmax: np.ndarray) -> str | None:
    """A reason no lengths hold the platform at this pose because a prescribed cable cannot keep its
    tension bounds, or None. A cable's shape for given ends and unstretched length is unique (its
    complementary energy is strictly convex: ``statics.cable.complementary_energy``), so a prescribed
    Lambda fixes the cable's forces at the pose whatever the other cables do: when that cable's end
    tension is below its floor, or its largest tension above its cap (by 1e-6 relative, far above
    the verified solve's error), the pose is out of reach at every Lambda_max."""
    if not fixed:
        return None
    r = robot
    ang = np.zeros(r.n_angles) if angles is None else np.asarray(angles, dtype=float)
    P = r.attachment_world(position, ang)
    l = np.linalg.norm(P - r.anchors, axis=1)
    L0 = l.copy()
    for i, lam in fixed:
        L0[i - 1] = lam * l[i - 1]
    Lr, Fr = scales(r, L0)
    u = cables_alone(r, L0, position, ang, Lr, Fr)[2].reshape(r.n, r.dim) * Fr  # verified below
    h, V = u[:, :-1], u[:, -1]
    ends = cable_ends(r, h, V, L0)
    w = r.weight_per_length
    for i, lam in fixed:
        k = i - 1
        if not np.linalg.norm(ends[k] - P[k]) <= 1e-9 * max(l[k], 1.0):
            continue  # not verified: no claim
        h2 = float(np.sum(h[k] ** 2))
        te, ta = math.sqrt(h2 + (w[k] * L0[k] - V[k]) ** 2), math.sqrt(h2 + V[k] ** 2)
        if te < tmin[k] * (1 - 1e-6):
            return (f"cable {i}, prescribed at Lambda = {lam:g}, has end tension {te:.6g} N at this pose, below its "
                    f"minimum {tmin[k]:.6g} N (a cable's forces for given ends and length are unique)")
        if max(te, ta) > tmax[k] * (1 + 1e-6):
            return (f"cable {i}, prescribed at Lambda = {lam:g}, has tension {max(te, ta):.6g} N at this pose, above "
                    f"its cap {tmax[k]:.6g} N (a cable's forces for given ends and length are unique)")
    return None


def certified_lambda_bound(robot: Robot, position, angles, tmax: np.ndarray, tmin: np.ndarray,
                           lambda_max: float, top: float = 1e3, rel: float = 1e-3) -> float | None:
    """The largest Lambda (to ``rel``, at most ``top``) at which ``capped_cone_proof`` still holds,
    from a ``lambda_max`` where it holds (None where it does not): a certified lower bound of the
    required Lambda*, since the relaxed pull sets grow with Lambda_max (the strip widens on both
    sides), so the certificate holding at some Lambda holds below it."""
    def holds(lam: float) -> bool:
        return capped_cone_proof(robot, position, angles, tmax, tmin, lam) is not None

    if not math.isfinite(lambda_max) or not holds(lambda_max):
        return None
    lo, hi = lambda_max, 2.0 * lambda_max
    while hi <= top and holds(hi):
        lo, hi = hi, 2.0 * hi
    if hi > top:
        return lo
    while hi - lo > rel * lo:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if holds(mid) else (lo, mid)
    return lo
