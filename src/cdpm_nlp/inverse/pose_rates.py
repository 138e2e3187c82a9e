"""Exact rates of a body robot's inverse solution along a path: dL0/dt (and, with a free
orientation, the platform's angle rates) when the pose moves with velocity v [m/s] and angle
rates w [rad/s].

At a certified optimum with active set A the KKT conditions F(z, p) = 0 (z: the free variables and
the active multipliers) are regular, so the solution is a smooth function of the pose and

    K dz/dt = -dF/dp dp/dt,   K = [[Hess L, J_A'], [J_A, 0]] (free variables),

the same implicit-function argument as the planar ``inverse.rates``. The NLP is scaled by a length
Lr and a force Fr chosen at each pose (``inverse.pose_nlp.BodyProblemData.data``); the physical
solution does not depend on them, so they are held at the current pose's values: then only the
target's and the prescribed angles' parameters move, dp/dt = (v / Lr, w), and dL0/dt = Lr dx_L0/dt.
(The horizontal-balance basis is held too: at a solution the whole horizontal balance holds, so
its rotation changes no row.) Variables at their bounds stay there.
"""
from __future__ import annotations

import numpy as np

from cdpm_nlp.compiled import newton
from cdpm_nlp.direct.pose import parameters
from cdpm_nlp.inverse.pose_nlp import build
from cdpm_nlp.inverse.result import InverseResult


def pose_rates(solver, res: InverseResult, velocity, angle_rate=None) -> tuple[np.ndarray, np.ndarray] | None:
    """(dL0/dt [m/s] per cable, d(angles)/dt [rad/s]) of a reached answer of ``solver`` (a
    BodyInverse) when its pose moves with ``velocity`` [m/s] and ``angle_rate`` [rad/s] (prescribed
    angles; None: constant); the angle rates are the prescribed ones, or the solution's own with
    a free orientation. None where the answer has no certified regular active set (a kink of the
    path of optima, or an answer IPOPT did not certify)."""
    r = solver.robot
    if not res.reached or res.duals is None or len(res.duals) < 4 or res.duals[3] is None:
        return None
    key, lam, _, act = res.duals[:4]
    obj, free = res.objective, res.free_orientation
    at = res.duals[4] if len(res.duals) > 4 else None
    if at is not None:  # a Newton answer: its KKT matrix at the solution, with the NLP's data there
        (K, fi, ei), x, p, Lr, hrank = at
        eq = np.zeros(lam.size, bool)
        eq[ei] = True
    else:
        t = np.asarray(res.position, dtype=float)
        ang = np.asarray(res.angles, dtype=float) if res.angles is not None else np.zeros(0)
        prob = solver.data.data(t, ang, res.lambda_max, obj, res.fixed, free, None)
        if key != (obj, prob["lbg"].size, prob["lbx"].size) or act.x_lo.size != prob["lbx"].size:
            return None
        c = res.cables
        x = solver.data.x0(prob, np.array([s.h for s in c]), np.array([s.V for s in c]),
                           np.array([s.L0 for s in c]), ang)
        p, Lr, hrank = prob["p"], prob["Lr"], prob["hrank"]
        lbx, ubx, lbg, ubg = prob["lbx"], prob["ubx"], prob["lbg"], prob["ubg"]
        fixed = act.x_lo | act.x_hi | (lbx == ubx)
        eq = (lbg == ubg) | act.g_lo | act.g_hi
        fi, ei = np.flatnonzero(~fixed), np.flatnonzero(eq)
        if ei.size > fi.size:
            return None
        K = None
    nlp = build(r, obj, free, hrank)
    lam_e = np.where(eq, np.asarray(lam, dtype=float), 0.0)
    if K is None:
        _, _, J, HL = solver._kkt(nlp)(x, p, lam_e)
        Jf = J[np.ix_(ei, fi)]
        K = np.block([[HL[np.ix_(fi, fi)], Jf.T], [Jf, np.zeros((ei.size, ei.size))]])
    # the parameter vector: [robot (scaled, direct.pose.parameters), target / Lr, angles, tension
    # scales, end_higher, basis]
    n, dim, na = r.n, r.dim, r.n_angles
    k0 = parameters(r, 1.0, 1.0).size
    dp = np.zeros(p.size)
    dp[k0:k0 + dim] = np.asarray(velocity, dtype=float).reshape(dim) / Lr
    if angle_rate is not None and na and not free:
        dp[k0 + dim:k0 + dim + na] = np.asarray(angle_rate, dtype=float).reshape(na)
    a1, a2 = (np.asarray(o).ravel() for o in solver._sens(nlp)(x, lam_e, p, dp))
    sol = newton.regular_solve(K, -np.concatenate([a1[fi], a2[ei]]))
    if sol is None:
        return None
    dx = np.zeros(x.size)
    dx[fi] = sol[:fi.size]
    dL0 = dx[n * dim:n * dim + n] * Lr
    if free:
        dang = dx[n * dim + n:n * dim + n + na]
    else:
        dang = np.zeros(na) if angle_rate is None else np.asarray(angle_rate, dtype=float).reshape(na)
    return dL0, dang
