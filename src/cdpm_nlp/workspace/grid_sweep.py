"""Workspace reachability sweeps: per target the IK status, the required sag Lambda*, and the
cables' aspect ratios, tensions and lengths at the scenario's Lambda_max; the exact boundary
Lambda* = Lambda_max and the reachable area (``workspace_edge``).

The grid is cut into fixed chunks (one grid column each, two for a column on an anchor's vertical;
solved bottom-up with continuation: each point starts from its converged neighbour, falling back to
the DK warm start). Chunks do not depend on the number of workers, so ``jobs=1``, ``jobs=N`` and a
Dask cluster give bit-identical results.
"""
from __future__ import annotations

import math
import os
import sys
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from cdpm_nlp.compiled import jit
from cdpm_nlp.errors import UsageError
from cdpm_nlp.inverse.scan import InverseSolver
from cdpm_nlp.workspace.pool import pmap
from cdpm_nlp.straight.paper import SagCostSolver
from cdpm_nlp.model.robot import InverseSettings, Scenario, WorkspaceGrid
from cdpm_nlp.compiled.status import IKStatus

STATUSES = ("reached", "unreachable", "failed")


@dataclass(frozen=True)
class SweepSettings:
    """What a sweep solves: sag bound Lambda_max [-] and objective for the per-point cable data."""

    lambda_max: float
    objective: str
    boundary_tol: float = 1e-9  # m, precision of the boundary points along grid lines
    sag_cost: bool = False  # also where straight-cable lengths put the end-effector (sagcost.py)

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


@dataclass
class WorkspaceResult:
    """Arrays indexed [iy, ix] (and [iy, ix, cable]); NaN where a quantity does not exist."""

    scenario: str
    grid: WorkspaceGrid
    settings: SweepSettings
    n: int
    status: np.ndarray  # (ny, nx) str
    required_lambda: np.ndarray  # (ny, nx)
    lam: np.ndarray  # (ny, nx, n)
    tension_end: np.ndarray
    tension_anchor: np.ndarray
    L0: np.ndarray
    length: np.ndarray
    point_time: np.ndarray  # (ny, nx) s
    sag_error: np.ndarray | None = None  # (ny, nx) m, see sagcost.py
    boundary: list[tuple[float, float]] = field(default_factory=list)
    boundary_segments: list[tuple[tuple[float, float], tuple[float, float]]] = field(default_factory=list)
    area: float = 0.0  # m^2 inside the refined boundary (``workspace_edge``): at most grid_area
    grid_area: float = 0.0
    wall_time: float = 0.0
    boundary_time: float = 0.0
    jobs: int = 1
    executor: str = "local"

    @property
    def counts(self) -> dict[str, int]:
        return {s: int(np.sum(self.status == s)) for s in STATUSES}

    @property
    def points(self) -> int:
        return int(self.status.size)

    @property
    def area_fraction(self) -> float:
        return self.area / self.grid_area if self.grid_area > 0 else float("nan")

    def summary_line(self) -> str:
        c = self.counts
        rate = self.points / self.wall_time if self.wall_time > 0 else float("nan")
        area = (f"reachable area {self.area:.4g} m^2 inside the refined boundary Lambda* = Lambda_max "
                f"({100 * self.area_fraction:.1f}% of the {self.grid_area:.4g} m^2 grid box)"
                if self.grid_area > 0 else "no reachable area (the grid is a line or a point)")
        return (f"{self.scenario} workspace {self.grid.nx}x{self.grid.ny} at Lambda_max = {self.settings.lambda_max:g}: "
                f"{c['reached']} reached, {c['unreachable']} unreachable, {c['failed']} failed; {area}; "
                f"{self.wall_time:.2f} s ({rate:.0f} points/s, {self.jobs} job{'s' if self.jobs != 1 else ''})")


# ---------------------------------------------------------------------------------------------- points
def _nan_point(n: int, status: str, req: float, t: float, reason: str = "") -> PointData:
    nan = np.full(n, np.nan)
    return PointData(status, req, nan, nan.copy(), nan.copy(), nan.copy(), nan.copy(), t, reason)


def _required(res) -> float:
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
        return _nan_point(n, "unreachable", np.nan, time.perf_counter() - t0, star.reason), (None, None)
    if not star.reached:
        proof = solver.unreachable_proof(target, s.lambda_max)  # Lambda* not found, but above the bound?
        if proof is not None:
            return _nan_point(n, "unreachable", np.nan, time.perf_counter() - t0, proof[0]), (None, None)
        return _nan_point(n, "failed", np.nan, time.perf_counter() - t0, star.reason), (None, None)
    req = _required(star)
    if s.beyond(req):
        return (_nan_point(n, "unreachable", req, time.perf_counter() - t0, "needs a larger Lambda_max"),
                (star.warm, None))
    if s.objective == "max":
        res = star
    else:
        res = solver.solve(target, objective=s.objective, lambda_max=s.lambda_max,
                           warm=w_obj if w_obj is not None else star.raw, required=False)
        if not res.reached:
            return _nan_point(n, "failed", req, time.perf_counter() - t0, res.reason), (star.warm, None)
    c = res.cables
    pd = PointData("reached", req, np.array([x.aspect_ratio for x in c]), np.array([x.tension_end for x in c]),
                   np.array([x.tension_anchor for x in c]), np.array([x.L0 for x in c]),
                   np.array([x.length for x in c]), time.perf_counter() - t0)
    return pd, (star.warm, res.warm)


def _solve_column(args) -> list[PointData]:
    """A chunk: one grid column, bottom-up with continuation (worker entry point); ``sides``: the
    domains where the exported C step takes the warm chains (``workspace_track``), or None."""
    scenario, settings, x, ys, sides = args
    solver = _solver_for(scenario)
    sag = _sag_for(scenario) if settings.sag_cost else None
    if sides is not None:
        out = _column_for(scenario, settings, sides).solve(x, ys)
    else:
        out, warm = [], (None, None)
        for y in ys:
            pd, warm = solve_point(solver, (x, y), settings, warm)
            out.append(pd)
    if sag is not None:  # the column's straight-cable comparison at once (``SagCostSolver.along``)
        for pd, cost in zip(out, sag.along([(x, y) for y in ys])):
            pd.sag_error = cost.error
    return out


_SOLVERS = threading.local()


def _solver_for(scenario: Scenario) -> InverseSolver:
    """One solver per robot and settings in each thread of each process (workers receive pickled
    copies; a solver's CasADi objects and buffers must not be shared between threads)."""
    key = (scenario.robot, scenario.inverse)
    cached = getattr(_SOLVERS, "entry", None)
    if cached is None or cached[0] != key:
        with jit.BUILD_LOCK:
            _SOLVERS.entry = (key, InverseSolver(scenario.robot, scenario.inverse))
    return _SOLVERS.entry[1]


def _column_for(scenario: Scenario, settings: SweepSettings, sides):
    """The C step's column solver (``workspace_track.Column``), cached like ``_solver_for``."""
    from cdpm_nlp.workspace.track import Column

    key = (scenario.robot, scenario.inverse, settings, sides)
    cached = getattr(_SOLVERS, "column", None)
    if cached is None or cached[0] != key:
        solver = _solver_for(scenario)
        with jit.BUILD_LOCK:
            _SOLVERS.column = (key, Column(solver, settings, sides))
    return _SOLVERS.column[1]


def _sag_for(scenario: Scenario) -> SagCostSolver:
    """The straight-cable solver of ``sagcost``, cached like ``_solver_for``."""
    key = (scenario.robot, scenario.inverse)
    cached = getattr(_SOLVERS, "sag", None)
    if cached is None or cached[0] != key:
        with jit.BUILD_LOCK:
            _SOLVERS.sag = (key, SagCostSolver(scenario.robot, scenario.inverse))
    return _SOLVERS.sag[1]


# ---------------------------------------------------------------------------------------------- executors
class _Progress:
    def __init__(self, total: int, enabled: bool, once=None) -> None:
        self.total, self.done, self.t0 = total, 0, time.perf_counter()
        self.enabled = enabled and sys.stderr.isatty()
        self._last = 0.0
        self._once = once

    def update(self, k: int) -> None:
        if self._once is not None:
            once, self._once = self._once, None
            once()
        self.done += k
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self._last < 0.1 and self.done < self.total:
            return
        self._last = now
        el = now - self.t0
        rate = self.done / el if el > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("inf")
        w = 30
        fill = int(w * self.done / self.total) if self.total else w
        sys.stderr.write(f"\r[{'#' * fill}{'.' * (w - fill)}] {self.done}/{self.total} points "
                         f"{rate:6.0f} pts/s ETA {eta:5.1f} s")
        if self.done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _map(fn, tasks, jobs: int, executor: str, scheduler: str | None, progress: _Progress, weight) -> list:
    if executor == "dask":
        try:
            from distributed import Client, as_completed
        except ImportError:
            raise UsageError("--executor dask needs the optional extra: pip install 'cdpm_nlp[dask]'") from None
        try:
            client = Client(scheduler, timeout="20s") if isinstance(scheduler, str) else scheduler
        except (OSError, TimeoutError) as exc:
            raise UsageError(f"--scheduler: cannot connect to {scheduler!r}: {exc}") from None
        try:
            futures = client.map(fn, tasks, pure=False)
            index = {f.key: i for i, f in enumerate(futures)}
            out = [None] * len(tasks)
            for fut in as_completed(futures):
                out[index[fut.key]] = fut.result()
                progress.update(weight(out[index[fut.key]]))
            return out
        finally:
            if isinstance(scheduler, str):
                client.close()
    return pmap(fn, tasks, jobs, on_result=lambda r: progress.update(weight(r)))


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
    of straight-cable lengths at every target (``sagcost``; about doubles the sweep's time).
    ``while_waiting()``: run once in this process while worker processes sweep (e.g. loading the
    plotting library; it runs after they are started, so they do not inherit its work half done)."""
    grid = grid or scenario.workspace
    if grid is None:
        raise UsageError("no workspace grid: the scenario has no workspace block and none was given")
    inv = scenario.inverse
    lm = inv.lambda_max if lambda_max is None else float(lambda_max)
    obj = inv.objective if objective is None else objective
    InverseSettings(lambda_max=lm, objective=obj)  # validates
    if executor not in ("local", "dask"):
        raise UsageError(f"executor: must be 'local' or 'dask', got {executor!r}")
    jobs = (os.cpu_count() or 1) if jobs is None else int(jobs)
    if jobs < 1:
        raise UsageError(f"jobs: must be >= 1, got {jobs}")
    settings = SweepSettings(lm, obj, sag_cost=sag_cost)
    xs, ys = grid.xs, grid.ys
    n = scenario.robot.n
    t0 = time.perf_counter()
    bar = _Progress(xs.size * ys.size, progress, while_waiting if jobs > 1 and executor == "local" else None)
    from cdpm_nlp.workspace.track import domains

    sides = domains(scenario.robot.anchors[:, 0], xs, ys.size)
    tasks, owner = _chunks(scenario, settings, xs, ys, sides)
    if executor == "local" and jobs > 1 and sys.platform.startswith("linux"):
        # built once here, the solvers are inherited by the forked workers (0.2-0.5 s each otherwise)
        _solver_for(scenario)
        if settings.sag_cost:
            _sag_for(scenario)
    done = _map(_solve_column, tasks, jobs, executor, scheduler, bar, len)
    cols = [[] for _ in xs]
    for ix, part in sorted(zip(owner, done), key=lambda t: t[0]):  # stable: a column's chunks in order
        cols[ix] += part
    ny, nx = ys.size, xs.size
    status = np.empty((ny, nx), dtype=object)
    req = np.full((ny, nx), np.nan)
    arr = {k: np.full((ny, nx, n), np.nan) for k in ("lam", "tension_end", "tension_anchor", "L0", "length")}
    pt = np.zeros((ny, nx))
    sag = np.full((ny, nx), np.nan)
    for ix, col in enumerate(cols):
        for iy, pd in enumerate(col):
            sag[iy, ix] = pd.sag_error
            status[iy, ix] = pd.status
            req[iy, ix] = pd.required_lambda
            pt[iy, ix] = pd.time
            for k in arr:
                arr[k][iy, ix] = getattr(pd, k)
    status = status.astype(str)
    res = WorkspaceResult(scenario.name, grid, settings, n, status, req, point_time=pt, jobs=jobs,
                          executor=executor, sag_error=sag if settings.sag_cost else None, **arr)
    res.grid_area = float((grid.x1 - grid.x0) * (grid.y1 - grid.y0))
    res.wall_time = time.perf_counter() - t0
    if boundary and nx > 1 and ny > 1:
        tb = time.perf_counter()
        from cdpm_nlp.workspace.edge import boundary

        boundary(res, scenario, settings, jobs, executor, scheduler)
        res.boundary_time = time.perf_counter() - tb
        res.wall_time = time.perf_counter() - t0
    return res
