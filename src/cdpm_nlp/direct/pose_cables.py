"""The cables of a body robot at a held pose: Newton's method on compatibility alone.

Each cable's shape is unique for its ends and length (its complementary energy is strictly convex)
and the cables are independent: dC/du is block diagonal, one dim x dim block per cable, and each
cable has its own step length, halved until its own residual falls (Armijo).

Fast path (``unrolled``): the first ``STEPS`` iterations written out in one CasADi function, with
the full Newton step of every cable, each accepted only where every unconverged cable's residual
falls by the Armijo factor (exactly the first trial of the loop ``newton_loop``), else the
iteration stops there (``stuck``) and the loop continues from that point with step halving: the
same iterates and the same answer as the loop alone, in one call instead of one per iteration and
trial. The function also returns the square system and its Jacobian at its last point (the
caller's next need), so that a trial pose costs one call where its cables settle quickly.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

# the step lengths tried per cable in each iteration of the unrolled function: 1, 1/2, ...
# 2^-(m-1) for m = LEVELS[k] in its k-th iteration (the first iteration at a trial pose is where
# the cables' step is cut most; later ones nearly always take the full step)
LEVELS = (8, 2, 2, 2, 2)  # the first the most (``ChartNewton.settle`` relies on it)
ARMIJO = 1e-4


def unrolled(cf: ca.Function, q, u, p, tol, n: int, dim: int, levels: tuple[int, ...] = LEVELS):
    """Symbolic (u_k, [k, stuck, converged, m, max |C| (inf where NaN)], C, dC/du there) after at most
    ``len(levels)`` iterations of ``newton_loop`` with ``levels[k]`` halvings from u, the pose q held; ``cf(vertcat(q, u), p) -> (C,
    dC/du)``. An iteration is taken while max |C| > tol (non-finite: not converged): each cable
    with |C_i| > tol takes the first step length a of 1, 1/2, ... with |C_i(u - a d)| <=
    (1 - ARMIJO a) |C_i(u)|, the others the full step. Where a cable finds none, u stays
    (``stuck``, m: the number of step lengths tried; the loop goes on where it tries more)."""
    C_of = ca.Function("compatibility", [cf.sx_in(0), cf.sx_in(1)], [cf.call([cf.sx_in(0), cf.sx_in(1)])[0]])

    def norms(C):
        return [ca.norm_2(C[i * dim:(i + 1) * dim]) for i in range(n)]

    def parts(v):
        C, Cu = cf(ca.vertcat(q, v), p)
        s = ca.sum1(C)
        return C, Cu, norms(C), ca.logic_and(ca.mmax(ca.fabs(C)) <= tol, s == s)  # s == s: no NaN

    C, Cu, nrm, conv = parts(u)
    k, done, spent = ca.SX(0), ca.SX(0), ca.SX(0)
    stuck = ca.SX(0)
    for m in levels:
        active = ca.logic_and(ca.logic_not(done), ca.logic_not(stuck))
        done = ca.logic_or(done, ca.logic_and(active, conv))
        going = ca.logic_and(active, ca.logic_not(conv))
        d = [ca.solve(Cu[i * dim:(i + 1) * dim, i * dim:(i + 1) * dim], C[i * dim:(i + 1) * dim]) for i in range(n)]
        # per cable, the step length chosen and whether one was found
        a, found = [ca.SX(0)] * n, [ca.SX(0)] * n
        for j in reversed(range(m)):
            aj = 0.5 ** j
            n1 = norms(C_of(ca.vertcat(q, u - aj * ca.vertcat(*d)), p))
            for i in range(n):
                fell = n1[i] <= (1 - ARMIJO * aj) * nrm[i]  # false for NaN
                a[i] = ca.if_else(fell, aj, a[i])
                found[i] = ca.logic_or(found[i], fell)
        miss = 0
        for i in range(n):
            todo = nrm[i] > tol
            a[i] = ca.if_else(todo, a[i], 1.0)
            miss = ca.logic_or(miss, ca.logic_and(todo, ca.logic_not(found[i])))
        u1 = u - ca.vertcat(*[a[i] * d[i] for i in range(n)])
        C1, Cu1, n1, conv1 = parts(u1)
        move = ca.logic_and(going, ca.logic_not(miss))
        spent = ca.if_else(ca.logic_and(going, miss), m, spent)
        stuck = spent > 0
        u, C, Cu = (ca.if_else(move, x1, x0) for x1, x0 in ((u1, u), (C1, C), (Cu1, Cu)))
        nrm = [ca.if_else(move, x1, x0) for x1, x0 in zip(n1, nrm)]
        conv = ca.if_else(move, conv1, conv)
        k = k + move
    s = ca.sum1(C)
    big = ca.if_else(s == s, ca.mmax(ca.fabs(C)), ca.inf)
    return u, ca.vertcat(k, stuck, ca.logic_and(ca.logic_not(stuck), conv), spent, big), C, Cu


def newton_loop(cable_fun, args, u: np.ndarray, n: int, dim: int, tol: float, max_iter: int,
                halvings: int) -> tuple[np.ndarray | None, int]:
    """The cables' Newton loop with per-cable step halving from u (``args(u) -> (x, p)``): (the
    forces u with max |C| <= tol, or None; function evaluations)."""
    C, Cu = cable_fun(*args(u))
    evals = 1
    nrm = np.linalg.norm(C.reshape(n, dim), axis=1)
    for _ in range(max_iter):
        if not np.all(np.isfinite(nrm)):
            return None, evals
        if float(np.max(np.abs(C))) <= tol:
            return u, evals
        try:
            d = np.linalg.solve(Cu, C).reshape(n, dim)
        except np.linalg.LinAlgError:
            return None, evals
        a = np.ones(n)
        todo = nrm > tol
        u0 = u.reshape(n, dim)
        for _ in range(halvings):
            u1 = (u0 - a[:, None] * d).ravel()
            C1, Cu1 = cable_fun(*args(u1))
            evals += 1
            n1 = np.linalg.norm(C1.reshape(n, dim), axis=1)
            bad = todo & ~(np.isfinite(n1) & (n1 <= (1 - ARMIJO * a) * nrm))
            if not bad.any():
                break
            a[bad] *= 0.5
        else:
            return (u if float(np.max(np.abs(C))) <= 1e3 * tol else None), evals
        u, C, Cu, nrm = u1, C1, Cu1, n1
    return None, evals
