"""The cables of a body robot at a held pose: Newton's method on compatibility alone.

Each cable's shape is unique for its ends and length (its complementary energy is strictly convex)
and the cables are independent: dC/du is block diagonal, one dim x dim block per cable, and each
cable has its own step length, halved until its own residual falls (Armijo): ``newton_loop``.

Fast path (``unrolled``): the loop's first iterations written out in one CasADi function, each
cable trying the step lengths 1, 1/2, ... of the loop (``LEVELS`` of them per iteration) and
taking the first its Armijo test accepts: the same iterates as the loop. Where a cable accepts
none, the function stops there (``stuck``) and the caller goes on (the loop, or the function again).
One call instead of one per iteration and trial. The function is an MX graph of calls to small SX
functions of the cables (compact C, quick to build).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

# the step lengths tried per cable in each iteration of the unrolled function: 1, 1/2, ...
# 2^-(m-1) for m = LEVELS[k] in its k-th iteration (the first iteration at a trial pose is where
# the cables' step is cut most; later ones nearly always take the full step)
LEVELS = (8, 2, 2, 2, 2)  # the first the most (``ChartNewton.settle`` relies on it)
ARMIJO = 1e-4


def _helpers(cf: ca.Function, n: int, dim: int):
    """SX functions of the cables: C alone; the Newton step d (block solves) with the per-cable
    norms of C and whether max |C| <= tol (NaN: no)."""
    xs, ps = ca.SX.sym("x", cf.sparsity_in(0)), ca.SX.sym("p", cf.sparsity_in(1))
    c_only = ca.Function("cables_C", [xs, ps], [cf(xs, ps)[0]])
    C, Cu, tol = ca.SX.sym("C", n * dim), ca.SX.sym("Cu", cf.sparsity_out(1)), ca.SX.sym("tol")
    blk = [slice(i * dim, (i + 1) * dim) for i in range(n)]
    d = ca.vertcat(*[ca.solve(Cu[b, b], C[b]) for b in blk])
    nrm = ca.vertcat(*[ca.norm_2(C[b]) for b in blk])
    s = ca.sum1(C)
    conv = ca.logic_and(ca.mmax(ca.fabs(C)) <= tol, s == s)
    big = ca.if_else(s == s, ca.mmax(ca.fabs(C)), ca.inf)
    step = ca.Function("cables_step", [C, Cu, tol], [d, nrm, conv, big])
    norms = ca.Function("cables_norms", [C], [nrm])
    return c_only, step, norms


def unrolled(cf: ca.Function, q, u, p, tol, n: int, dim: int, levels: tuple[int, ...] = LEVELS):
    """(u_k, [k, stuck, converged, m, max |C| (inf where NaN)], C, dC/du there) after at most
    ``len(levels)`` iterations of ``newton_loop`` with ``levels[k]`` halvings from u, the pose q
    held (MX expressions); ``cf(vertcat(q, u), p) -> (C, dC/du)``. An iteration is taken while
    max |C| > tol (non-finite: not converged): each cable with |C_i| > tol takes the first step
    length a of 1, 1/2, ... with |C_i(u - a d)| <= (1 - ARMIJO a) |C_i(u)|, the others the full
    step. Where a cable finds none, u stays (``stuck``, m: the number of lengths tried)."""
    c_only, step, norms = _helpers(cf, n, dim)
    spread = ca.DM(np.kron(np.eye(n), np.ones((dim, 1))))  # a per-cable value to its dim rows

    C, Cu = cf(ca.vertcat(q, u), p)
    d, nrm, conv, _ = step(C, Cu, tol)
    k, done, spent, stuck = ca.MX(0), ca.MX(0), ca.MX(0), ca.MX(0)
    ones = ca.DM.ones(n)
    for m in levels:
        active = ca.logic_and(ca.logic_not(done), ca.logic_not(stuck))
        done = ca.logic_or(done, ca.logic_and(active, conv))
        going = ca.logic_and(active, ca.logic_not(conv))
        a, found = ca.MX.zeros(n), ca.MX.zeros(n)
        for j in reversed(range(m)):
            aj = 0.5 ** j
            fell = norms(c_only(ca.vertcat(q, u - aj * d), p)) <= (1 - ARMIJO * aj) * nrm  # false for NaN
            a = ca.if_else(fell, aj * ones, a)
            found = ca.logic_or(found, fell)
        todo = nrm > tol
        a = ca.if_else(todo, a, ones)
        miss = ca.mmax(ca.logic_and(todo, ca.logic_not(found)))
        u1 = u - ca.mtimes(spread, a) * d
        C1, Cu1 = cf(ca.vertcat(q, u1), p)
        d1, n1, conv1, _ = step(C1, Cu1, tol)
        move = ca.logic_and(going, ca.logic_not(miss))
        spent = ca.if_else(ca.logic_and(going, miss), m, spent)
        stuck = spent > 0
        u, C, Cu, d, nrm, conv = (ca.if_else(move, x1, x0) for x1, x0 in
                                  ((u1, u), (C1, C), (Cu1, Cu), (d1, d), (n1, nrm), (conv1, conv)))
        k = k + move
    big = step(C, Cu, tol)[3]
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


def packed_mx(name: str, inputs: list, outputs: list) -> tuple[ca.Function, list[tuple[int, ...]]]:
    """``compiled.fastcall.pack`` for MX expressions of MX symbols ``inputs`` (vectors): one flat
    input, one flat dense output, and the output shapes."""
    flat = ca.MX.sym("z", sum(x.shape[0] for x in inputs))
    cuts = np.cumsum([0] + [x.shape[0] for x in inputs]).tolist()
    f = ca.Function(f"{name}_inner", inputs, outputs)
    res = f(*ca.vertsplit(flat, cuts))
    res = list(res) if isinstance(res, (list, tuple)) else [res]
    return (ca.Function(name, [flat], [ca.vertcat(*[ca.vec(ca.densify(r)) for r in res])]),
            [tuple(r.shape) for r in res])
