"""One target of the planar sweep (``grid_sweep``): the sweep's settings, a point's data, and its
solve: Lambda* (objective 'max' without sag bound), then the requested objective at Lambda_max,
each from the neighbour's answer. The lowest module of the planar sweep: ``track`` (the C step's
columns), ``edge`` (the boundary) and ``grid_sweep`` build on it."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from cdpm_nlp.compiled.status import IKStatus
from cdpm_nlp.inverse.scan import InverseSolver


@dataclass(frozen=True)
class SweepSettings:
    """What a sweep solves: sag bound Lambda_max [-] and objective for the per-point cable data."""

    lambda_max: float
    objective: str
    boundary_tol: float = 1e-9  # m, precision of the boundary points along grid lines
    sag_cost: bool = False  # also where straight-cable lengths put the end-effector (straight.solver)

    def beyond(self, lam):
        """Does a required sag Lambda* [-] exceed Lambda_max (to rounding, 1e-9 relative)? The
        sweep's 'unreachable' test, by the solver and the C step alike; elementwise."""
        return lam > self.lambda_max * (1 + 1e-9)


@dataclass
class PointData:
    status: str
    required_lambda: float  # nan when no Lambda_max reaches the target
    lam: np.ndarray
    tension_end: np.ndarray
    tension_anchor: np.ndarray
    L0: np.ndarray
    length: np.ndarray
    time: float
    reason: str = ""
    sag_error: float = math.nan  # m: how far straight-cable lengths put the end-effector from it


def nan_point(n: int, status: str, req: float, t: float, reason: str = "") -> PointData:
    """A point without cable data (unreachable or failed)."""
    nan = np.full(n, np.nan)
    return PointData(status, req, nan, nan.copy(), nan.copy(), nan.copy(), nan.copy(), t, reason)


def required(res) -> float:
    """Lambda* of a reached 'max' solve without sag bound: its required_lambda, or, with cables
    prescribed (inverse.fixed), where the result carries none, the largest aspect ratio of the
    optimum (the prescribed ones included): the smallest Lambda_max that reaches the target."""
    if res.required_lambda is not None:
        return float(res.required_lambda)
    return float(max(c.aspect_ratio for c in res.cables))


def solve_point(solver: InverseSolver, target, s: SweepSettings, warm=(None, None)):
    """One grid point: Lambda* from the 'max' objective without sag bound, then the requested
    objective at Lambda_max. ``warm`` holds the neighbour's two solutions (max, objective);
    returns (PointData, warm starts for the next point)."""
    t0 = time.perf_counter()
    n = solver.robot.n
    w_star, w_obj = warm
    star = solver.solve(target, objective="max", lambda_max=math.inf, warm=w_star, required=False)
    if star.status is IKStatus.UNREACHABLE:
        return nan_point(n, "unreachable", np.nan, time.perf_counter() - t0, star.reason), (None, None)
    if not star.reached:
        proof = solver.unreachable_proof(target, s.lambda_max)  # Lambda* not found, but above the bound?
        if proof is not None:
            return nan_point(n, "unreachable", np.nan, time.perf_counter() - t0, proof[0]), (None, None)
        return nan_point(n, "failed", np.nan, time.perf_counter() - t0, star.reason), (None, None)
    req = required(star)
    if s.beyond(req):
        return (nan_point(n, "unreachable", req, time.perf_counter() - t0, "needs a larger Lambda_max"),
                (star.warm, None))
    if s.objective == "max":
        res = star
    else:
        res = solver.solve(target, objective=s.objective, lambda_max=s.lambda_max,
                           warm=w_obj if w_obj is not None else star.raw, required=False)
        if not res.reached:
            return nan_point(n, "failed", req, time.perf_counter() - t0, res.reason), (star.warm, None)
    c = res.cables
    pd = PointData("reached", req, np.array([x.aspect_ratio for x in c]), np.array([x.tension_end for x in c]),
                   np.array([x.tension_anchor for x in c]), np.array([x.L0 for x in c]),
                   np.array([x.length for x in c]), time.perf_counter() - t0)
    return pd, (star.warm, res.warm)
