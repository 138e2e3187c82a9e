"""A lower bound on an IK solve: one evaluation of the Eq. 6 residual and its Jacobian, called
from Python and inside one CasADi map call."""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

from _baseline import Residual, casadi_residual, dk_start
from _common import Timer
from cdpm_nlp import InverseSolver


def _eval_times(f: ca.Function, u: np.ndarray, t: np.ndarray, calls: int, batch: int = 1000) -> tuple[float, float]:
    """Time [s] of one call of f(u, t) from Python, and per evaluation inside one f.map(batch) call."""
    for _ in range(200):
        f(u, t)
    with Timer():
        a = time.perf_counter()
        for _ in range(calls):
            f(u, t)
        dt = (time.perf_counter() - a) / calls
    fmap = f.map(batch, "serial")
    U, T = np.tile(u[:, None], (1, batch)), np.tile(t[:, None], (1, batch))
    fmap(U, T)
    with Timer():
        per = []
        for _ in range(max(3, calls // batch)):
            a = time.perf_counter()
            fmap(U, T)
            per.append((time.perf_counter() - a) / batch)
    return dt, float(np.median(per))


def bench_lower_bound(sc, rj: ca.Function, targets: np.ndarray, calls: int) -> dict:
    ik = InverseSolver(sc.robot, sc.inverse)
    t = np.asarray(targets[0], dtype=float)
    R = Residual(sc.robot, t)
    u = R.scaled(*dk_start(ik, t))
    dt, dc = _eval_times(rj, u, t, calls)
    lt, lc = _eval_times(casadi_residual(sc.robot, literal=True), u, t, calls)
    n = sc.robot.n
    return {"residual_jacobian_us": dt * 1e6, "calls": calls, "residual_jacobian_in_c_us": dc * 1e6,
            "in_c_batch": 1000, "in_c_reps": max(3, calls // 1000), "rows": 2 * n + 2, "unknowns": 3 * n,
            "literal_3n": {"rows": 3 * n, "residual_jacobian_us": lt * 1e6, "residual_jacobian_in_c_us": lc * 1e6},
            "note": "residual_jacobian_us: one call of ca.Function(u, target) -> (r, dr/du) (SX, from Python, "
                    "NumPy in/out); residual_jacobian_in_c_us: the same per evaluation inside one "
                    "Function.map(1000) call (no Python overhead). The 2n + 2 smooth rows are the ones the "
                    "baselines solve; literal_3n: the paper's 3n rows as printed (|end_i - target| rows are "
                    "not differentiable at a solution; timed at the DK start)"}
