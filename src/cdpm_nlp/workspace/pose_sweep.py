"""Constant-orientation workspace of a body robot: per grid point the verdict at Lambda_max, the
required sag Lambda* (the min-max Lambda optimum without sag bound) and the cables' aspect ratios,
tensions and lengths; the reachable volume (area, planar) with its bracket (``measure``), in one ``result.WorkspaceResult``.

The grid is cut into lines along y (one per x, z), each solved with continuation: every point
starts from its neighbour's answer, falling back to the multistart of ``body_ik``. A point without
a neighbour's min-max answer, or where straight cables within the tension bounds cannot hold the
platform, is first tried against the sag-bounded certificate
(``BodyInverse.excluded``): when it holds, the point is unreachable (exact) and its Lambda* comes
from the DK start alone (``BodyInverse.required_from_dk``; NaN if that finds none). Lines do not
depend on the number of workers, so any ``jobs`` and a Dask cluster give bit-identical results
(``executors``).
"""
from __future__ import annotations

import math
import time

import numpy as np

from cdpm_nlp.compiled.status import IKStatus
from cdpm_nlp.inverse.pose import BodyInverse
from cdpm_nlp.model.scenario_types import Scenario, WorkspaceGrid
from cdpm_nlp.straight.solver import SagCostSolver
from cdpm_nlp.workspace import executors
from cdpm_nlp.workspace.result import WorkspaceResult


def _line(task):
    """One grid line along y: [(status, Lambda*, lam, T_end, T_anchor, L0, length, sag error)] per point."""
    robot, settings, lambda_max, objective, angles, points, sag_cost = task
    solver = BodyInverse(robot, settings, compiled=True)
    sag = SagCostSolver(robot, settings, compiled=True) if sag_cost else None
    out, warm_max, warm_obj = [], None, None
    errs = [math.nan] * len(points)
    if sag is not None:  # the line's straight-cable comparison at once (``SagCostSolver.along``)
        errs = [c.error for c in sag.along(points, None if angles is None else [angles] * len(points))]
    for p, err in zip(points, errs):
        nan = np.full(robot.n, np.nan)
        if solver.excluded(p, angles, lambda_max, screen=warm_max is not None) is not None:
            # no lengths within Lambda_max reach p (exact); Lambda* from the DK start alone, as the
            # straight-cable starts end in local infeasibility at such points (BodyInverse docs)
            need = solver.required_from_dk(p, angles)
            if not need <= lambda_max * (1 + 1e-9):
                out.append(("unreachable", need, nan, nan, nan, nan, nan, err))
                warm_obj = None
                continue
        m = solver.solve(p, angles, lambda_max=math.inf, objective="max", warm=warm_max)
        need = float(np.max(m.aspect_ratios)) if m.reached else math.nan
        if m.reached and need > lambda_max * (1 + 1e-9) and warm_max is not None:
            # a continued min-max answer is a local optimum of its own: before an 'unreachable'
            # verdict the point is solved afresh (the multistart, and its own min-max solve)
            m = solver.solve(p, angles, lambda_max=math.inf, objective="max")
            need = float(np.max(m.aspect_ratios)) if m.reached else math.nan
        if m.reached and need > lambda_max * (1 + 1e-9):
            res = solver.solve(p, angles, lambda_max=lambda_max, objective=objective)
            status = res.status.value
            if res.status is IKStatus.UNREACHABLE and res.required_lambda is not None:
                need = min(need, float(res.required_lambda))
        else:
            res = solver.solve(p, angles, lambda_max=lambda_max, objective=objective, warm=warm_obj or warm_max)
            status = res.status.value
            if res.status is IKStatus.UNREACHABLE and res.required_lambda is not None and math.isnan(need):
                need = float(res.required_lambda)
        if res.reached and not need <= float(res.aspect_ratios.max()):
            need = float(res.aspect_ratios.max())  # Lambda* is at most the largest Lambda of any solution
        warm_max = m if m.reached else None
        warm_obj = res if res.reached else None
        if res is not None and res.reached:
            out.append((status, need, res.aspect_ratios, np.array([c.tension_end for c in res.cables]),
                        np.array([c.tension_anchor for c in res.cables]), np.array([c.L0 for c in res.cables]),
                        np.array([c.length for c in res.cables]), err))
        else:
            out.append((status, need, nan, nan, nan, nan, nan, err))
    return out


def sweep(sc: Scenario, grid: WorkspaceGrid | None = None, *, lambda_max: float | None = None,
          objective: str | None = None, jobs: int | None = None, executor: str = "local", scheduler=None,
          sag_cost: bool = False) -> WorkspaceResult:
    """Solve every point of the constant-orientation grid (the scenario's unless given) on ``jobs``
    local processes (default: all cores) or a Dask scheduler (address or distributed.Client) with
    ``executor='dask'``; with ``sag_cost`` also where straight-cable lengths put the platform
    (``straight.solver``)."""
    grid = grid or sc.workspace
    r = sc.robot
    lam_max = sc.inverse.lambda_max if lambda_max is None else float(lambda_max)
    jobs = executors.check(executor, jobs)
    obj = sc.inverse.objective if objective is None else objective
    angles = None if grid.orientation is None or not r.rigid else np.radians(grid.orientation)
    axes = grid.values()
    shape = grid.shape
    others = [(ix, iz) for ix in range(shape[0]) for iz in range(shape[2] if len(shape) == 3 else 1)]
    tasks = []
    for ix, iz in others:
        pts = [np.array([axes[0][ix], y] + ([axes[2][iz]] if len(shape) == 3 else [])) for y in axes[1]]
        tasks.append((r, sc.inverse, lam_max, obj, angles, pts, sag_cost))
    t0 = time.perf_counter()
    lines = executors.map_tasks(_line, tasks, jobs, executor, scheduler)
    n = r.n
    status = np.empty(shape, dtype=object)
    req = np.full(shape, np.nan)
    arrays = [np.full((*shape, n), np.nan) for _ in range(5)]
    sag = np.full(shape, np.nan)
    for (ix, iz), line in zip(others, lines):
        for iy, (st, need, *vals, err) in enumerate(line):
            idx = (ix, iy, iz) if len(shape) == 3 else (ix, iy)
            status[idx], req[idx], sag[idx] = st, need, err
            for arr, v in zip(arrays, vals):
                arr[idx] = v
    return WorkspaceResult(sc.name, grid, lam_max, obj, status.astype(str), req, *arrays,
                           sag_error=sag if sag_cost else None, wall_time=time.perf_counter() - t0, jobs=jobs,
                           executor=executor)
