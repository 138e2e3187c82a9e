"""Exact rates of the inverse solution along a path: dL0/dt when the target moves with velocity v.

At a certified optimum with active set A the KKT conditions F(z, p(T)) = 0 (z: the free variables
and the active multipliers; the variables at their bounds follow the bounds) are regular, so the
solution is a smooth function of the target T and, by the implicit function theorem,

    K dz/dt = -(dF/dp dp/dt + dF/dx_B dx_B/dt),   K = [[Hess L, J_A'], [J_A, 0]] (free variables)

with dp/dt the derivative of the NLP's parameters (anchors, target and cable data over the scales
Lr = max chord, Fr = M g + sum w_i l_i, ``ik_nlp.ProblemData.data``) and x_B the variables at bounds
proportional to the chords (the length bounds). The physical rates follow from L0 = x_L0 Lr; they
do not depend on the scaling chosen. None where the answer is not a certified regular point.
"""
from __future__ import annotations

import numpy as np

from . import newton
from .ik_result import InverseResult


def _dp(prob: dict, robot, target: np.ndarray, v: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, float]:
    """(dp/dt, d lbar/dt, dLr/dt) of ``ProblemData.data``'s parameters for a target velocity v."""
    a, w, EA = robot.anchors, robot.weight_per_length, robot.EA
    d = target - a
    l, Lr, Fr = prob["l"], prob["Lr"], prob["Fr"]
    dl = d @ v / l
    k = int(np.argmax(l))
    dLr = float(dl[k])
    dFr = float(np.sum(w * dl))
    p = prob["p"]
    dp = np.zeros_like(p)
    dp[:2 * n] = -a.T.ravel() / Lr**2 * dLr
    dp[2 * n:2 * n + 2] = v / Lr - target / Lr**2 * dLr
    dp[2 * n + 2:3 * n + 2] = w * (dLr * Fr - Lr * dFr) / Fr**2
    dp[3 * n + 2:4 * n + 2] = -EA * dFr / Fr**2
    dp[4 * n + 2:5 * n + 2] = (dLr * l - Lr * dl) / l**2
    dp[5 * n + 2] = -robot.weight * dFr / Fr**2
    # (Fr/T)^2 terms scale with Fr^2; vdir and end_higher are constant along a smooth stretch
    dp[6 * n + 3:8 * n + 3] = p[6 * n + 3:8 * n + 3] * 2 * dFr / Fr
    capped = np.isfinite(prob["tmax"])
    dp[6 * n + 3:7 * n + 3][~capped] = 0.0
    dp[7 * n + 3:8 * n + 3][~(prob["tmin"] > 0)] = 0.0
    dlbar = (dl * Lr - l * dLr) / Lr**2
    return dp, dlbar, dLr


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
