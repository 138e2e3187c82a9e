"""Exact rates of the inverse solution along a path: dL0/dt when the target moves with velocity v.

At a certified optimum with active set A the KKT conditions F(z, p(T)) = 0 (z: the free variables
and the active multipliers; the variables at their bounds follow the bounds) are regular, so the
solution is a smooth function of the target T and, by the implicit function theorem,

    K dz/dt = -(dF/dp dp/dt + dF/dx_B dx_B/dt),   K = [[Hess L, J_A'], [J_A, 0]] (free variables)

with dp/dt the derivative of the NLP's parameters (anchors, target and cable data over the scales
Lr = max chord, Fr = M g + sum w_i l_i, ``inverse.scan_nlp.ProblemData.data``) and x_B the variables at bounds
proportional to the chords (the length bounds). The physical rates follow from L0 = x_L0 Lr; they
do not depend on the scaling chosen. None where the answer is not a certified regular point.
"""
from __future__ import annotations

import numpy as np

from cdpm_nlp.compiled import newton
from cdpm_nlp.inverse.result import InverseResult


def _dp(prob: dict, robot, target: np.ndarray, v: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, float]:
    """(dp/dt, d lbar/dt, dLr/dt) of ``ProblemData.data``'s parameters for a target velocity v
    (``dp_many`` of one target)."""
    dp, dlbar, dLr = dp_many(robot, prob["p"][None], prob["l"][None], np.array([prob["Lr"]]), np.array([prob["Fr"]]),
                             np.asarray(target, dtype=float)[None], np.asarray(v, dtype=float)[None],
                             np.isfinite(prob["tmax"]), prob["tmin"] > 0)
    return dp[0], dlbar[0], float(dLr[0])


def length_rates(solver, result: InverseResult, velocity) -> np.ndarray | None:
    """dL0_i/dt [m/s] of a reached answer of ``solver`` (an InverseSolver) when its target moves
    with ``velocity`` (vx, vy) [m/s]; None where the active set is not regular (a kink of the path
    of optima, e.g. a bound becoming active) or the answer carries no certified active set."""
    if not result.reached or result.warm is None or result.raw is None:
        return None
    robot, local = solver.robot, solver.local
    n = robot.n
    ws = result.warm
    obj = result.objective
    target = np.asarray(result.target, dtype=float)
    v = np.asarray(velocity, dtype=float).reshape(2)
    fx = tuple((i - 1, lam) for i, lam in result.fixed)
    lam = np.asarray(ws.lam_g, dtype=float)
    L = np.arange(2 * n, 3 * n)
    if ws.kkt is not None and np.isin(L, ws.kkt[0][1]).all():
        # a Newton answer of the plain problem with every length free: its own KKT matrix at the
        # solution (no variable at a bound moves: dx_B = 0)
        (K, fi, ei), x, prob = ws.kkt
        eq = np.zeros(lam.size, bool)
        eq[ei] = True
        dp, dlbar, dLr = _dp(prob, robot, target, v, n)
        a1, a2 = (np.asarray(o).ravel() for o in local.sens(obj)(x, np.where(eq, lam, 0.0), prob["p"], dp))
        rhs = -np.concatenate([a1[fi], a2[ei]])
        dxB = np.zeros(x.size)
    else:
        H, V, L0 = result.raw
        folded = V - robot.weight_per_length * L0 < 0
        prob = local.problem.data(target, result.lambda_max, obj, fx, None, folded)
        x = local.problem.x0(prob, obj, H, V, L0)
        act = ws.active
        if lam.size != prob["lbg"].size or act.x_lo.size != x.size:
            return None
        lbx, ubx, lbg, ubg = prob["lbx"], prob["ubx"], prob["lbg"], prob["ubg"]
        fixed = act.x_lo | act.x_hi | (lbx == ubx)
        eq = (lbg == ubg) | act.g_lo | act.g_hi
        free = ~fixed
        fi, ei, Fi = np.flatnonzero(free), np.flatnonzero(eq), np.flatnonzero(fixed)
        if ei.size > fi.size:
            return None
        _, _, J, HL = local._kkt[obj](x, prob["p"], np.where(eq, lam, 0.0))
        dp, dlbar, dLr = _dp(prob, robot, target, v, n)
        # variables at bounds: H, V at 0 stay there; lengths at a bound (a multiple of lbar) follow it
        dxB = np.zeros(x.size)
        dxB[L] = np.where(fixed[L], x[L] * dlbar / prob["lbar"], 0.0)
        a1, a2 = (np.asarray(o).ravel() for o in local.sens(obj)(x, np.where(eq, lam, 0.0), prob["p"], dp))
        K = np.block([[HL[np.ix_(fi, fi)], J[np.ix_(ei, fi)].T], [J[np.ix_(ei, fi)], np.zeros((ei.size, ei.size))]])
        rhs = -np.concatenate([a1[fi] + HL[np.ix_(fi, Fi)] @ dxB[Fi], a2[ei] + J[np.ix_(ei, Fi)] @ dxB[Fi]])
    sol = newton.regular_solve(K, rhs)
    if sol is None:
        return None
    dx = dxB.copy()
    dx[fi] = sol[:fi.size]
    return dx[L] * prob["Lr"] + x[L] * dLr


# ---------------------------------------------------------------------------------------------- stacked
def dp_many(robot, P: np.ndarray, l: np.ndarray, Lr: np.ndarray, Fr: np.ndarray, targets: np.ndarray,
            v: np.ndarray, capped: np.ndarray, floored: np.ndarray):
    """``_dp`` at K targets at once (rows): (dp/dt (K, np), d lbar/dt (K, n), dLr/dt (K,)); P, l,
    Lr, Fr: the parameters, chords and scales at each target; capped, floored: (n,) which cables
    have a finite tension cap, a positive end-tension floor (constant along a smooth stretch)."""
    a, w, EA = robot.anchors, robot.weight_per_length, robot.EA
    n, K = robot.n, P.shape[0]
    d = targets[:, None, :] - a[None]
    dl = np.einsum("kij,kj->ki", d, v) / l
    dLr = dl[np.arange(K), np.argmax(l, axis=1)]
    dFr = dl @ w
    Lc, Fc, dLc, dFc = Lr[:, None], Fr[:, None], dLr[:, None], dFr[:, None]
    dp = np.zeros_like(P)
    dp[:, :2 * n] = -a.T.ravel()[None] / Lc**2 * dLc
    dp[:, 2 * n:2 * n + 2] = v / Lc - targets / Lc**2 * dLc
    dp[:, 2 * n + 2:3 * n + 2] = w * (dLc * Fc - Lc * dFc) / Fc**2
    dp[:, 3 * n + 2:4 * n + 2] = -EA * dFc / Fc**2
    dp[:, 4 * n + 2:5 * n + 2] = (dLc * l - Lc * dl) / l**2
    dp[:, 5 * n + 2] = -robot.weight * dFr / Fr**2
    dp[:, 6 * n + 3:8 * n + 3] = P[:, 6 * n + 3:8 * n + 3] * 2 * dFc / Fc
    dp[:, 6 * n + 3 + np.flatnonzero(~capped)] = 0.0
    dp[:, 7 * n + 3 + np.flatnonzero(~floored)] = 0.0
    return dp, (dl * Lc - l * dLc) / Lc**2, dLr


def rates_many(local, objective: str, X: np.ndarray, lam: np.ndarray, P: np.ndarray, free: np.ndarray,
               eq: np.ndarray, lbar: np.ndarray, Lr: np.ndarray, dp: np.ndarray, dlbar: np.ndarray,
               dLr: np.ndarray) -> np.ndarray:
    """dL0/dt [m/s] (K, n) of K certified answers at once, as ``length_rates`` computes each (NaN
    where its KKT matrix is singular or ill-conditioned): X (K, nx) the scaled solutions, lam (K, ng)
    their multipliers, P their parameters, free (K, nx) the variables off their bounds, eq (K, ng)
    the active rows, lbar, Lr their chords over the largest and the largest, and ``dp_many``'s
    derivatives. One mapped call of the Newton method's KKT function and of the sensitivity, then
    stacked solves per active set."""
    K, nx = X.shape
    ng, n = lam.shape[1], lbar.shape[1]
    N = nx + ng
    lam_eq = np.where(eq, lam, 0.0)
    kkt = local._kkt[objective].step.function
    M = _mapped_columns(kkt, np.hstack([X, lam_eq, P, np.zeros((K, nx + 2 * ng))]))[:N * N]
    M = M.reshape(N, N, K, order="F").transpose(2, 0, 1)
    sens = _mapped_columns(local.sens(objective).function, np.hstack([X, lam_eq, P, dp]))
    L = np.arange(2 * n, 3 * n)
    dxB = np.zeros((K, nx))
    dxB[:, L] = np.where(free[:, L], 0.0, X[:, L] * dlbar / lbar)
    r1 = sens[:nx].T + np.einsum("kij,kj->ki", M[:, :nx, :nx], dxB)
    r2 = sens[nx:nx + ng].T + np.einsum("kij,kj->ki", M[:, nx:, :nx], dxB)
    rates = np.full((K, n), np.nan)
    patterns, which = np.unique(np.hstack([free, eq]), axis=0, return_inverse=True)
    for g, pattern in enumerate(patterns):
        ks = np.flatnonzero(which.ravel() == g)
        fi, ei = np.flatnonzero(pattern[:nx]), np.flatnonzero(pattern[nx:])
        if ei.size > fi.size:
            continue
        idx = np.concatenate([fi, nx + ei])
        sol = _regular_solve_many(M[np.ix_(ks, idx, idx)], -np.hstack([r1[np.ix_(ks, fi)], r2[np.ix_(ks, ei)]]))
        dx = dxB[ks]
        dx[:, fi] = sol[:, :fi.size]
        rates[ks] = dx[:, L] * Lr[ks, None] + X[np.ix_(ks, L)] * dLr[ks, None]
    return rates


MAP_SIZES = (16, 64, 256)  # the mapped functions' sizes (each built once): short rows padded, long ones chunked


def _mapped_columns(fn, Z: np.ndarray) -> np.ndarray:
    """The outputs (nout, K) of ``fn`` at each row of Z (K, nin), through mapped calls of the sizes
    MAP_SIZES (a map of a new size costs as much as a few hundred evaluations)."""
    from cdpm_nlp.compiled.fastcall import mapped

    K = Z.shape[0]
    out = np.empty((fn.nnz_out(0), K))
    k = 0
    while k < K:
        size = next((s for s in MAP_SIZES if s >= K - k), MAP_SIZES[-1])
        chunk = Z[k:k + size]
        if chunk.shape[0] < size:  # padded with copies of its first row (valid inputs)
            chunk = np.vstack([chunk, np.repeat(chunk[:1], size - chunk.shape[0], axis=0)])
        take = min(size, K - k)
        out[:, k:k + take] = mapped(fn, size)(chunk.T)[:, :take]
        k += take
    return out


def _regular_solve_many(K: np.ndarray, rhs: np.ndarray, cond_max: float = 1e14) -> np.ndarray:
    """``compiled.newton.regular_solve`` of each K[k], rhs[k]; rows of NaN where it gives None."""
    try:
        Ki = np.linalg.inv(K)
    except np.linalg.LinAlgError:  # some singular: one by one
        out = np.full(rhs.shape, np.nan)
        for k in range(K.shape[0]):
            s = newton.regular_solve(K[k], rhs[k], cond_max)
            if s is not None:
                out[k] = s
        return out
    sol = np.einsum("kij,kj->ki", Ki, rhs)
    cond = np.abs(K).sum(axis=1).max(axis=1) * np.abs(Ki).sum(axis=1).max(axis=1)
    sol[~np.all(np.isfinite(sol), axis=1) | (cond > cond_max)] = np.nan
    return sol
