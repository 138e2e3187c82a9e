"""Active-set Newton method for a CasADi NLP: the fast path for warm-started solves.

Given an active set guessed from a neighbouring solution, the KKT conditions

    grad f + J_E^T lam_E = 0 (free variables),   g_E(x) = b_E

are solved by Newton's method (exact Hessian of the Lagrangian). The answer is accepted only when
it is a verified strict local minimum of the full NLP: every inactive constraint and bound holds,
every active multiplier has the sign of its bound, and the reduced Hessian is positive definite.
Otherwise the caller falls back to IPOPT. Multiplier signs follow CasADi: lam > 0 at an upper
bound, lam < 0 at a lower bound, and grad f + J^T lam_g + lam_x = 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from cdpm_nlp.compiled.fastcall import Packed, pack


@dataclass(frozen=True)
class ActiveSet:
    """Which bounds hold with equality: variables at lower/upper bound, constraint rows at lower/upper."""

    x_lo: np.ndarray
    x_hi: np.ndarray
    g_lo: np.ndarray
    g_hi: np.ndarray


def identify(x, g, lbx, ubx, lbg, ubg, tol: float = 1e-7, lam_x=None, lam_g=None) -> ActiveSet:
    """Active set of a solution: bounds met within ``tol`` (relative, floor 1) and, when the
    multipliers are given, holding with a multiplier of the bound's sign (a tiny value that merely
    sits near a bound, like the H of an almost weightless slack cable, is not active)."""
    def at(v, b, lam, sign):
        near = np.isfinite(b) & (np.abs(v - b) <= tol * np.maximum(1.0, np.abs(b)))
        if lam is None:
            return near
        lam = np.asarray(lam, dtype=float)
        floor = 1e-10 * max(1.0, float(np.max(np.abs(lam), initial=0.0)))
        # an identification function: at an (interior-point) solution an active bound has a
        # multiplier much larger than its slack, an inactive one the reverse
        return near & (sign * lam > np.maximum(floor, 1e3 * np.abs(v - b)))

    eqx, eqg = lbx == ubx, lbg == ubg
    return ActiveSet(at(x, lbx, lam_x, -1) | (eqx & np.isfinite(lbx)), at(x, ubx, lam_x, 1) | (eqx & np.isfinite(ubx)),
                     at(g, lbg, lam_g, -1) | (eqg & np.isfinite(lbg)), at(g, ubg, lam_g, 1) | (eqg & np.isfinite(ubg)))


@dataclass
class NewtonResult:
    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    ok: bool
    iterations: int
    reason: str = ""
    next_active: ActiveSet | None = None  # the active set the failed checks point to, if any
    active: ActiveSet | None = None  # the active set of a certified solution
    alternatives: tuple[ActiveSet, ...] = ()  # further candidates after next_active, best first
    # of a certified solution: the KKT matrix of its active set at x, [[Hess L, J_A'], [J_A, 0]] over
    # (free variables, active rows), with those index arrays (for the rates, ``inverse.pose_rates``)
    kkt: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None


def kkt_function(name: str, X: ca.SX, p: ca.SX, f: ca.SX, G: ca.SX):
    """The packed function (``compiled.fastcall.pack``) of the Newton method, built once per NLP:
    (x, lam_g, p, free, eq, b) -> (M, r, |F|, max |r_p|, max |r_d|), one iteration's data.

    M = [[Hessian of f + lam_g' g, J'], [J, 0]] and r = [-grad f; b - g] hold the KKT system of every
    active set (its rows and columns are picked out of them); F = (r_d, r_p) is the KKT residual,
    r_d = grad f + J' lam on the free variables (free = 1), r_p = g - b on the active rows (eq = 1),
    where lam = 0.
    """
    nx, ng = X.shape[0], G.shape[0]
    lam = ca.SX.sym("lam_g", ng)
    hess, _ = ca.hessian(f + ca.dot(lam, G), X)
    grad, jac = ca.gradient(f, X), ca.jacobian(G, X)
    free, eq, b = ca.SX.sym("free", nx), ca.SX.sym("eq", ng), ca.SX.sym("b", ng)
    rd = free * (grad + ca.mtimes(jac.T, lam))
    rp = eq * (G - b)
    nrm = ca.sqrt(ca.sumsqr(rd) + ca.sumsqr(rp))
    M = ca.blockcat([[hess, jac.T], [jac, ca.SX.zeros(ng, ng)]])
    return pack(name, [X, lam, p, free, eq, b],
                [M, ca.vertcat(-grad, b - G), nrm, ca.mmax(ca.fabs(rp)), ca.mmax(ca.fabs(rd))])


class KKT:
    """The compiled ``kkt_function`` of one NLP (one instance per solver: not thread-safe)."""

    def __init__(self, function, shapes, *, compile: bool = True, quick: bool = False) -> None:
        self.step = Packed(function, shapes, compile=compile, quick=quick)

    def __call__(self, x, p, lam):
        """(grad f, g, jac g, Hessian of f + lam' g) at x."""
        x, lam = np.asarray(x, dtype=float), np.asarray(lam, dtype=float)
        nx, ng = x.size, lam.size
        M, r = self.step(x, lam, p, np.zeros(nx), np.zeros(ng), np.zeros(ng))[:2]
        return -r[:nx], -r[nx:], M[nx:, :nx], M[:nx, :nx]


def solve(kkt, p, x0, lam_g0, lbx, ubx, lbg, ubg, act: ActiveSet,
          max_iter: int = 40, tol: float = 1e-12, max_step: float = 0.5, rank_lam=None) -> NewtonResult:
    """Newton on the KKT system with the active set ``act``; see the module docstring.

    Globalised by backtracking on the norm of the KKT residual F = (grad L on the free variables,
    active constraints - bounds): the Newton direction solves J_F d = -F exactly, so it descends
    on |F|^2 from anywhere J_F is regular. Steps are also capped at ``max_step`` (relative) so that
    trial points stay where the cable functions are defined. An overdetermined active set is not
    solved: the sets with inequality rows released are suggested instead, the rows with the smallest
    multipliers ``rank_lam`` (default ``lam_g0``) first."""
    x = np.array(x0, dtype=float)
    lam = np.array(lam_g0, dtype=float)
    fixed = act.x_lo | act.x_hi | (lbx == ubx)
    x[act.x_lo] = lbx[act.x_lo]
    x[act.x_hi & ~act.x_lo] = ubx[act.x_hi & ~act.x_lo]
    free = ~fixed
    eq = (lbg == ubg) | act.g_lo | act.g_hi
    lam[~eq] = 0.0
    nf, ne = int(free.sum()), int(eq.sum())
    if ne > nf:
        # overdetermined: suggest releasing active inequality rows, smallest multipliers first
        lam0 = np.asarray(lam_g0 if rank_lam is None else rank_lam, dtype=float)
        rows = np.flatnonzero(eq & (lbg != ubg) & (lam0 != 0))  # rows that were active before
        rows = rows[np.argsort(np.abs(lam0[rows]), kind="stable")]
        k = ne - nf
        drops = [rows[:k]] if k > 1 else [rows[j:j + 1] for j in range(rows.size)]
        sets = []
        for drop in drops if rows.size >= k else []:
            keep = np.ones(lbg.size, bool)
            keep[drop] = False
            sets.append(ActiveSet(act.x_lo, act.x_hi, act.g_lo & keep, act.g_hi & keep))
        return NewtonResult(x, lam, np.zeros_like(x), False, 0, "more active constraints than free variables",
                            sets[0] if sets else None, alternatives=tuple(sets[1:]))
    fi, ei = np.flatnonzero(free), np.flatnonzero(eq)
    bfull = np.where(eq, np.where(act.g_hi & ~act.g_lo, ubg, lbg), 0.0)
    step = kkt.step.bind(p, free.astype(float), eq.astype(float), bfull, copy=False)
    nx = x.size
    N = nx + lbg.size
    idx = np.concatenate([fi, nx + ei])  # the rows and columns of M for this active set
    pick = idx[None, :] * N + idx[:, None]  # M is stored column-major

    def evaluate(xv, lv):
        M, r, nrm, rp, rd = step(np.concatenate([xv, lv]))
        return float(nrm[0]), float(rp[0]), float(rd[0]), (M, r)

    nrm, rp, rd, (M, r) = evaluate(x, lam)
    fresh = True  # the buffer holds the data of x (not of a rejected trial point)
    it = 0
    for it in range(1, max_iter + 1):
        if not math.isfinite(nrm):
            return NewtonResult(x, lam, np.zeros_like(x), False, it, "non-finite KKT residual")
        if it > 1 and rp <= 1e-14 and rd <= tol:
            break
        # (M and r are views of the function's buffer: used up before the next evaluation)
        K = M.ravel(order="F").take(pick)
        rhs = r.take(idx)
        try:
            sol = np.linalg.solve(K, rhs)
        except np.linalg.LinAlgError:
            return NewtonResult(x, lam, np.zeros_like(x), False, it, "singular KKT matrix")
        if not np.isfinite(sol).all():
            return NewtonResult(x, lam, np.zeros_like(x), False, it, "non-finite Newton step")
        dx = np.zeros(nx)
        dx[fi] = sol[:nf]
        dlam = np.zeros(lam.size)
        dlam[ei] = sol[nf:] - lam[ei]
        big = float(np.abs(dx).max()) / (max_step * max(1.0, float(np.abs(x).max())))
        alpha = 1.0 / big if big > 1.0 else 1.0
        for _ in range(12):
            xt = x + alpha * dx
            lt = lam + alpha * dlam
            trial = evaluate(xt, lt)
            fresh = False
            # accept a decrease of |F|, or any finite point once |F| is at rounding level
            if math.isfinite(trial[0]) and (trial[0] <= (1 - 1e-4 * alpha) * nrm or nrm <= 1e-13):
                break
            alpha *= 0.5
        else:
            # no step reduces |F|: at its rounding floor (an ill-conditioned KKT matrix) this is
            # convergence, to be certified below like any other; elsewhere a failure
            if rp <= 1e-12 and rd <= 1e-9:
                break
            return NewtonResult(x, lam, np.zeros_like(x), False, it, "no descent of the KKT residual")
        x, lam = xt, lt
        nrm, rp, rd, (M, r) = trial
        fresh = True
    else:
        return NewtonResult(x, lam, np.zeros_like(x), False, it, "no convergence")
    if not fresh:
        _, _, _, (M, r) = evaluate(x, lam)
    # the parts of the last evaluation (views of the buffer, as above: no evaluation follows)
    J, gf, G = M[nx:, :nx], -r[:nx], bfull - r[nx:]
    Kf = M.ravel(order="F").take(pick)  # the KKT matrix of this active set at x
    JE = Kf[nf:, :nf]
    # first-order conditions of the full problem; on failure, the active set they suggest
    lam_x = -(gf + J.T @ lam)
    lam_x[free] = 0.0
    sl = 1e-10
    ineq = ~((lbg == ubg))
    g_below = ~eq & (G < lbg - sl * np.maximum(1, np.abs(lbg)))
    g_above = ~eq & (G > ubg + sl * np.maximum(1, np.abs(ubg)))
    x_below = ~fixed & (x < lbx - sl * np.maximum(1, np.abs(lbx)))
    x_above = ~fixed & (x > ubx + sl * np.maximum(1, np.abs(ubx)))
    mtol = 1e-10 * max(1.0, float(np.abs(lam).max()) if lam.size else 0.0)
    bx = lbx != ubx
    g_release = ineq & ((act.g_lo & ~act.g_hi & (lam > mtol)) | (act.g_hi & ~act.g_lo & (lam < -mtol)))
    x_release = bx & ((act.x_lo & ~act.x_hi & (lam_x > mtol)) | (act.x_hi & ~act.x_lo & (lam_x < -mtol)))
    if g_below.any() or g_above.any() or x_below.any() or x_above.any() or g_release.any() or x_release.any():
        nxt = ActiveSet((act.x_lo & ~x_release) | x_below, (act.x_hi & ~x_release) | x_above,
                        (act.g_lo & ~g_release) | g_below, (act.g_hi & ~g_release) | g_above)
        reason = ("an inactive constraint or bound is violated" if (g_below | g_above).any() or (x_below | x_above).any()
                  else "a multiplier has the wrong sign")
        return NewtonResult(x, lam, lam_x, False, it, reason, nxt)
    # second-order condition: Hessian of the Lagrangian positive definite on the null space of J_E
    if nf > ne:
        HF = Kf[:nf, :nf]
        if ne:
            # a basis of the null space of J_E: from a QR factorisation when its diagonal shows full
            # rank clearly (a third of an SVD's cost for the body robots' 30 x 32), else the SVD's
            Q, R = np.linalg.qr(JE.T, mode="complete")
            d = np.abs(np.diag(R))
            if d.min() > 1e-8 * max(1.0, float(d.max())):
                Z = Q[:, ne:]
            else:
                _, s, vt = np.linalg.svd(JE)
                rank = int(np.sum(s > 1e-12 * max(1.0, s[0])))
                Z = vt[rank:].T
        else:
            Z = np.eye(nf)
        if Z.shape[1]:
            ev = np.linalg.eigvalsh(Z.T @ HF @ Z)
            if ev[0] <= 1e-12 * max(1.0, abs(ev[-1])):
                return NewtonResult(x, lam, lam_x, False, it, "reduced Hessian not positive definite")
    return NewtonResult(x, lam, lam_x, True, it, active=act, kkt=(Kf, fi, ei))


def secant_factor(p0, p1, p2) -> float | None:
    """The step ratio k = |p2 - p1| / |p1 - p0| of a secant predictor z2 ~ z1 + k (z1 - z0) along a
    chain of parameters p0 -> p1 -> p2 (targets, poses), or None where the chain is not straight
    (a turn of more than 2.6 degrees), stalls, or more than doubles its step: there the last
    solution itself is the better start."""
    d1, d2 = np.subtract(p1, p0, dtype=float).ravel(), np.subtract(p2, p1, dtype=float).ravel()
    n1, n2 = float(np.linalg.norm(d1)), float(np.linalg.norm(d2))
    if n1 == 0 or n2 == 0 or n2 > 2 * n1 or float(d1 @ d2) < 0.999 * n1 * n2:
        return None
    return n2 / n1


def _key(act: ActiveSet) -> bytes:
    return np.concatenate([act.x_lo, act.x_hi, act.g_lo, act.g_hi]).tobytes()


def solve_active_set(kkt, p, x0, lam_g0, lbx, ubx, lbg, ubg, act: ActiveSet, changes: int = 5,
                     **kw) -> NewtonResult:
    """``solve`` with up to ``changes`` active-set corrections, each time from the same start: a
    primal-dual active-set search. Constraints found violated are added and those with a multiplier
    of the wrong sign released; of an overdetermined set, the rows are released in the order of the
    multipliers of the last point solved (its own suggestions first, then earlier ones). No set is
    tried twice. The answer carries the same certification as ``solve``."""
    iters, seen, pending, rank, r = 0, set(), [act], None, None
    while pending and len(seen) <= changes:
        act = pending.pop(0)
        if _key(act) in seen:
            continue
        seen.add(_key(act))
        r = solve(kkt, p, x0, lam_g0, lbx, ubx, lbg, ubg, act, rank_lam=rank, **kw)
        iters += r.iterations
        if r.ok:
            break
        if r.next_active is not None and r.iterations > 0:
            rank = r.lam_g  # multipliers at a point that solved the previous set
        pending = [a for a in (r.next_active, *r.alternatives) if a is not None] + pending
    r.iterations = iters
    return r


def regular_solve(K: np.ndarray, rhs: np.ndarray, cond_max: float = 1e14) -> np.ndarray | None:
    """K^-1 rhs, or None where K is singular or its 1-norm condition number exceeds ``cond_max``
    (computed from the inverse: a fifth of an SVD's cost on the KKT matrices of this package)."""
    try:
        Ki = np.linalg.inv(K)
    except np.linalg.LinAlgError:
        return None
    sol = Ki @ rhs
    if not np.all(np.isfinite(sol)) or np.abs(K).sum(axis=0).max() * np.abs(Ki).sum(axis=0).max() > cond_max:
        return None
    return sol
