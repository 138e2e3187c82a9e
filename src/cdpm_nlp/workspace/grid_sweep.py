"""Workspace reachability sweeps: per target the IK status, the required sag Lambda*, and the
cables' aspect ratios, tensions and lengths at the scenario's Lambda_max; the exact boundary
Lambda* = Lambda_max and the reachable area (``edge``).

The grid is cut into fixed chunks (one grid column each, two for a column on an anchor's vertical;
solved bottom-up with continuation: each point starts from its converged neighbour, falling back to
the DK warm start). Chunks do not depend on the number of workers, so ``jobs=1``, ``jobs=N`` and a
Dask cluster give bit-identical results (``executors``).
"""
from __future__ import annotations

import sys
import time

import numpy as np

from cdpm_nlp.errors import UsageError
from cdpm_nlp.model.settings import InverseSettings
from cdpm_nlp.model.scenario_types import Scenario, WorkspaceGrid
from cdpm_nlp.workspace import executors
from cdpm_nlp.workspace.edge import boundary as refine_boundary
from cdpm_nlp.workspace.grid_point import PointData, SweepSettings, solve_point
from cdpm_nlp.workspace.result import STATUSES, WorkspaceResult
from cdpm_nlp.workspace.grid_solvers import column_for, sag_for, solver_for
from cdpm_nlp.workspace.track import domains

__all__ = ["STATUSES", "PointData", "SweepSettings", "WorkspaceResult", "solve_point", "sweep"]


def _solve_column(args) -> list[PointData]:
    """A chunk: one grid column, bottom-up with continuation (worker entry point); ``sides``: the
    domains where the exported C step takes the warm chains (``workspace_track``), or None."""
    scenario, settings, x, ys, sides = args
    solver = solver_for(scenario)
    sag = sag_for(scenario) if settings.sag_cost else None
    if sides is not None:
        out = column_for(scenario, settings, sides).solve(x, ys)
    else:
        out, warm = [], (None, None)
        for y in ys:
            pd, warm = solve_point(solver, (x, y), settings, warm)
            out.append(pd)
    if sag is not None:  # the column's straight-cable comparison at once (``SagCostSolver.along``)
        for pd, cost in zip(out, sag.along([(x, y) for y in ys])):
            pd.sag_error = cost.error
    return out


# ---------------------------------------------------------------------------------------------- sweep
def _chunks(scenario: Scenario, settings: SweepSettings, xs, ys, sides) -> tuple[list, list[int]]:
    """The sweep's tasks and the grid column of each: one chunk per column (solved bottom-up with
    continuation), but two for a column on an anchor's vertical, where the family is scanned at
    every point (half the sweep's work on CSA's grid: one chunk would leave the other workers
    idle). The columns nearest an anchor's vertical come first, for the same reason. The chunks
    depend on the grid alone, not on the workers."""
    yl = [float(y) for y in ys]
    gap = np.min(np.abs(np.asarray(xs, dtype=float)[:, None] - scenario.robot.anchors[None, :, 0]), axis=1)
    tasks, owner = [], []
    for ix in np.argsort(gap, kind="stable"):
        parts = [yl[:len(yl) // 2], yl[len(yl) // 2:]] if gap[ix] == 0 and len(yl) >= 4 else [yl]
        for part in parts:
            tasks.append((scenario, settings, float(xs[ix]), part, sides))
            owner.append(int(ix))
    return tasks, owner


def sweep(scenario: Scenario, grid: WorkspaceGrid | None = None, *, lambda_max: float | None = None,
          objective: str | None = None, jobs: int | None = None, executor: str = "local",
          scheduler=None, progress: bool = False, boundary: bool = True, sag_cost: bool = False,
          while_waiting=None) -> WorkspaceResult:
    """Solve every grid target; ``jobs`` local processes (default: all cores) or a Dask scheduler
    (address or distributed.Client) with ``executor='dask'``. ``sag_cost``: also the position error
    of straight-cable lengths at every target (``straight.solver``; about doubles the sweep's time).
    ``while_waiting()``: run once in this process while worker processes sweep (e.g. loading the
    plotting library; it runs after they are started, so they do not inherit its work half done)."""
    grid = grid or scenario.workspace
    if grid is None:
        raise UsageError("no workspace grid: the scenario has no workspace block and none was given")
    inv = scenario.inverse
    lm = inv.lambda_max if lambda_max is None else float(lambda_max)
    obj = inv.objective if objective is None else objective
    InverseSettings(lambda_max=lm, objective=obj)  # validates
    jobs = executors.check(executor, jobs)
    settings = SweepSettings(lm, obj, sag_cost=sag_cost)
    xs, ys = grid.xs, grid.ys
    n = scenario.robot.n
    t0 = time.perf_counter()
    bar = executors.Progress(xs.size * ys.size, progress, while_waiting if jobs > 1 and executor == "local" else None)
    sides = domains(scenario.robot.anchors[:, 0], xs, ys.size)
    tasks, owner = _chunks(scenario, settings, xs, ys, sides)
    if executor == "local" and jobs > 1 and sys.platform.startswith("linux"):
        # built once here, the solvers are inherited by the forked workers (0.2-0.5 s each otherwise)
        solver_for(scenario)
        if settings.sag_cost:
            sag_for(scenario)
    done = executors.map_tasks(_solve_column, tasks, jobs, executor, scheduler, bar)
    cols = [[] for _ in xs]
    for ix, part in sorted(zip(owner, done), key=lambda t: t[0]):  # stable: a column's chunks in order
        cols[ix] += part
    nx, ny = xs.size, ys.size
    status = np.empty((nx, ny), dtype=object)
    req = np.full((nx, ny), np.nan)
    arr = {k: np.full((nx, ny, n), np.nan) for k in ("lam", "tension_end", "tension_anchor", "L0", "length")}
    pt = np.zeros((nx, ny))
    sag = np.full((nx, ny), np.nan)
    for ix, col in enumerate(cols):
        for iy, pd in enumerate(col):
            sag[ix, iy] = pd.sag_error
            status[ix, iy] = pd.status
            req[ix, iy] = pd.required_lambda
            pt[ix, iy] = pd.time
            for k in arr:
                arr[k][ix, iy] = getattr(pd, k)
    status = status.astype(str)
    res = WorkspaceResult(scenario.name, grid, lm, obj, status, req, point_time=pt, jobs=jobs, executor=executor,
                          sag_error=sag if settings.sag_cost else None, boundary_tol=settings.boundary_tol,
                          area=0.0, **arr)
    res.wall_time = time.perf_counter() - t0
    if boundary and nx > 1 and ny > 1:
        tb = time.perf_counter()
        refine_boundary(res, scenario, settings, jobs, executor, scheduler)
        res.boundary_time = time.perf_counter() - tb
        res.wall_time = time.perf_counter() - t0
    return res
