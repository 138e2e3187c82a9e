"""Solving a path for winch control: each sample warm-started from the previous one, the exact
length rates dL0/dt, a check that the redundancy stays on one branch, and the unreachable (or
failed) stretches; and lists of independent targets (``ik --targets``).

Each sample k is ``InverseSolver.solve(target_k, objective=..., warm=previous.warm, required=False)``
(``previous.warm`` is None after a sample that was not reached: that sample starts cold). Nothing
stops at an unreachable sample: every sample is solved, and the stretches of consecutive samples
that were not reached are reported with their times and reason.

**Branch check.** The inverse problem has an (n - 2)-dimensional family of solutions, and the
optimum may jump between branches of it (a winch would have to jump with it). With the exact rates
r = dL0/dt at both ends of a step (``sensitivity.length_rates``), a smooth step obeys the
trapezoidal rule

    dL0 = L0(t_k) - L0(t_k-1) = (r_k-1 + r_k) dt / 2 + O(dt^3 L0'''),

and where L0(t) has a kink inside the step (a bound becoming active, a polyline corner, a jump of
the profile's acceleration) the residual is at most |r_k - r_k-1| dt / 2 (the rate jumps once).
A step is flagged when, for some cable,

    |dL0 - (r_k-1 + r_k) dt / 2| > max(JUMP_FLOOR_M, JUMP_FACTOR * |r_k - r_k-1| dt / 2),

with JUMP_FLOOR_M = 1e-6 m (well above the solver's precision, 1e-9 m and better, and the smooth
O(dt^3) term at winch-control rates) and JUMP_FACTOR = 10 (a margin of 10 over the largest
residual a single kink can cause). A jump between branches changes L0 by an amount that no pose
change explains, and is flagged. A step at whose ends a rate is not defined (``length_rates``
returns None: no certified regular active set) cannot be checked; those steps are counted
("unchecked") and never flagged.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from cdpm_nlp.errors import UsageError
from cdpm_nlp.inverse.scan import InverseSolver
from cdpm_nlp.model.paths import PathSamples, PathSpec
from cdpm_nlp.model.robot import InverseSettings, Robot
from cdpm_nlp.compiled.status import check_interrupted

JUMP_FLOOR_M = 1e-6  # m
JUMP_FACTOR = 10.0
STATUSES = ("reached", "unreachable", "failed")
BRANCH_RULE = (f"step k-1 -> k flagged when |dL0_i - (r_i(k-1) + r_i(k)) dt / 2| > max({JUMP_FLOOR_M:g} m, "
               f"{JUMP_FACTOR:g} |r_i(k) - r_i(k-1)| dt / 2) for some cable i, r = exact dL0/dt; steps where a "
               "rate is undefined are unchecked")


def _length_rates():
    """sensitivity.length_rates, or None when this build does not have it."""
    try:
        from cdpm_nlp.inverse.rates import length_rates
    except ImportError:  # pragma: no cover - shipped with the package
        return None
    return length_rates


def branch_check(dt: float, dL0: np.ndarray, r_prev: np.ndarray, r_now: np.ndarray):
    """The branch check of one step (module docstring): (flag, residual [m], tolerance [m]) per cable."""
    resid = dL0 - 0.5 * (r_prev + r_now) * dt
    tol = np.maximum(JUMP_FLOOR_M, JUMP_FACTOR * 0.5 * np.abs(r_now - r_prev) * dt)
    return bool(np.any(np.abs(resid) > tol)), resid, tol


@dataclass
class PointsRun:
    """Per sample (k of them) and cable (n): arrays in SI units, NaN where there is no number
    (a sample not reached; a rate not defined; a sag cost that could not be computed)."""

    n: int
    position: np.ndarray  # (k, dim) m
    status: np.ndarray  # (k,) str
    reason: list[str]
    required_lambda: np.ndarray  # (k,) from the unreached solves (NaN: none, or not computed)
    L0: np.ndarray  # (k, n) m
    H: np.ndarray  # (k, n) N
    V: np.ndarray  # (k, n) N
    tension_end: np.ndarray
    tension_anchor: np.ndarray
    lam: np.ndarray
    sag_error: np.ndarray | None  # (k,) m, None without the sag cost
    method: list[str]
    sample_time: np.ndarray  # (k,) s: solve, rates and sag cost of each sample (the sag column's batch shared)
    optimal: np.ndarray | None = None  # (k,) False: reached (verified) but its optimality not certified
    wall_time: float = 0.0
    sag_reason: list[str] | None = None  # (k,) why a reached sample's sag_error is NaN ("" where it is not)

    def sag_gaps(self) -> list[dict] | None:
        """``sag_gaps`` of the run (None without the sag cost)."""
        return None if self.sag_error is None else sag_gaps(self.reached, self.sag_error, self.sag_reason)

    @property
    def counts(self) -> dict[str, int]:
        return {s: int(np.sum(self.status == s)) for s in STATUSES}

    @property
    def reached(self) -> np.ndarray:
        return self.status == "reached"


@dataclass
class PathRun(PointsRun):
    """A solved path: the PointsRun arrays plus times, rates and the branch check."""

    name: str = ""
    source: str = "scenario"  # or the CSV file it was read from
    spec: PathSpec | None = None
    samples: PathSamples | None = None
    objective: str = "sum"
    lambda_max: float = 1.1
    rate_hz: float | None = None
    rate: np.ndarray | None = None  # (k, n) m/s, NaN where undefined
    branch_jump: np.ndarray | None = None  # (k,) 1 where the step into sample k is flagged
    checked: np.ndarray | None = None  # (k,) the step into sample k was checked
    flagged: list[dict] = field(default_factory=list)

    @property
    def t(self) -> np.ndarray:
        return self.samples.t

    def stretches(self) -> list[dict]:
        """Runs of consecutive samples that were not reached, with the same status: start and end
        time [s] (the first and last such sample), samples, the first sample's reason, and the
        largest required Lambda* over the stretch (None when no Lambda_max reaches some sample or
        none was computed)."""
        return stretches(self.t, self.status, self.reason, self.required_lambda)

    @property
    def unchecked(self) -> np.ndarray:
        """Indices k of steps k-1 -> k between reached samples that could not be checked."""
        both = self.reached[1:] & self.reached[:-1]
        return np.flatnonzero(both & ~self.checked[1:]) + 1

    def summary(self) -> dict:
        c = self.counts
        ok = self.reached
        rate = np.abs(self.rate[ok]) if self.rate is not None else np.empty(0)
        rate = rate[np.isfinite(rate)]
        tmax = np.fmax(self.tension_end, self.tension_anchor)[ok]
        un = self.unchecked
        uncertified = np.flatnonzero(ok & ~self.optimal) if self.optimal is not None else np.empty(0, dtype=int)
        return {
            "samples": int(self.status.size), **c,
            "reached_not_certified_optimal": int(uncertified.size),
            "not_certified_optimal_at_t_s": [float(self.t[k]) for k in uncertified[:50]],
            "stretches": self.stretches(),
            "flagged_steps": self.flagged,
            "checked_steps": int(np.sum(self.checked)),
            "unchecked_steps": int(un.size),
            "unchecked_steps_at_t_s": [float(self.t[k]) for k in un[:50]],
            "max_abs_dL0dt_m_per_s": float(rate.max()) if rate.size else None,
            "max_abs_dL0dt_per_cable_m_per_s": [_nanmax(np.abs(self.rate[ok, i])) for i in range(self.n)]
            if self.rate is not None else None,
            "max_tension_N": float(tmax.max()) if tmax.size else None,
            "max_tension_per_cable_N": [_nanmax(tmax[:, i]) for i in range(self.n)] if tmax.size else None,
            "max_lambda": float(np.nanmax(self.lam[ok])) if ok.any() else None,
            "max_sag_error_m": _nanmax(self.sag_error[ok]) if self.sag_error is not None else None,
            # reached samples whose straight-cable comparison has no number, and why
            "sag_error_missing": None if self.sag_error is None else
            [{**g, "first_t_s": float(self.t[g["first_sample"]])} for g in self.sag_gaps()],
        }


def sag_gaps(reached, error, reason=None) -> list[dict]:
    """The reached samples (or targets) whose sag error is NaN, grouped by ``reason`` (one string
    per sample): [{"reason", "samples", "first_sample"}], the most frequent first."""
    groups: dict[str, list[int]] = {}
    for k in np.flatnonzero(np.asarray(reached) & ~np.isfinite(np.asarray(error, dtype=float))):
        groups.setdefault((reason[k] if reason is not None else "") or "not computed", []).append(int(k))
    return [{"reason": why, "samples": len(ks), "first_sample": ks[0]}
            for why, ks in sorted(groups.items(), key=lambda g: (-len(g[1]), g[1][0]))]


def _nanmax(a) -> float | None:
    a = np.asarray(a, dtype=float)
    a = a[np.isfinite(a)]
    return float(a.max()) if a.size else None


def stretches(t: np.ndarray, status: np.ndarray, reason: list[str], required: np.ndarray) -> list[dict]:
    out = []
    k, K = 0, status.size
    while k < K:
        if status[k] == "reached":
            k += 1
            continue
        j = k
        while j + 1 < K and status[j + 1] == status[k]:
            j += 1
        req = required[k:j + 1]
        out.append({"status": str(status[k]), "start_t_s": float(t[k]), "end_t_s": float(t[j]),
                    "first_sample": k, "last_sample": j, "samples": j - k + 1, "reason": reason[k],
                    "largest_required_lambda": None if status[k] != "unreachable" or not np.all(np.isfinite(req))
                    else float(req.max())})
        k = j + 1
    return out


def _empty(k: int, n: int, dim: int, sag: bool) -> dict:
    nan = lambda *s: np.full(s, np.nan)  # noqa: E731
    return dict(n=n, position=nan(k, dim), status=np.array(["failed"] * k, dtype=object), reason=[""] * k,
                required_lambda=nan(k), L0=nan(k, n), H=nan(k, n), V=nan(k, n), tension_end=nan(k, n),
                tension_anchor=nan(k, n), lam=nan(k, n), sag_error=nan(k) if sag else None, method=[""] * k,
                sample_time=np.zeros(k), optimal=np.ones(k, dtype=bool), sag_reason=[""] * k if sag else None)


def _record(arr: dict, k: int, res) -> None:
    arr["status"][k] = res.status.value
    arr["reason"][k] = res.reason
    arr["method"][k] = res.method
    if res.required_lambda is not None and not res.reached:
        arr["required_lambda"][k] = res.required_lambda
    if res.reached:
        arr["optimal"][k] = bool(getattr(res, "optimal", True))
        c = res.cables
        arr["L0"][k] = [x.L0 for x in c]
        arr["H"][k] = [x.H for x in c]
        arr["V"][k] = [x.V for x in c]
        arr["tension_end"][k] = [x.tension_end for x in c]
        arr["tension_anchor"][k] = [x.tension_anchor for x in c]
        arr["lam"][k] = [x.aspect_ratio for x in c]


class _Progress:
    """A progress line on stderr about every 10 % of the samples (and not more than every 2 s)."""

    def __init__(self, say, total: int, noun: str = "samples") -> None:
        self.say, self.total, self.t0, self.last, self.noun = say, total, time.perf_counter(), -math.inf, noun
        self.next = max(total // 10, 1)

    def __call__(self, k: int) -> None:
        if self.say is None or (k < self.next and k < self.total):
            return
        now = time.perf_counter()
        self.next = k + max(self.total // 10, 1)
        if now - self.last < 2.0 and k < self.total:
            return
        self.last = now
        self.say(f"  {k}/{self.total} {self.noun} ({(now - self.t0):.1f} s)")


def solve_path(robot: Robot, settings: InverseSettings | None, samples: PathSamples, *, name: str = "path",
               source: str = "scenario", spec: PathSpec | None = None, objective: str | None = None,
               sag_cost: bool = True, rate_hz: float | None = None, say=None,
               solver: InverseSolver | None = None, sag_solver=None) -> PathRun:
    """Solve every sample of ``samples`` in order (warm-chained), with the exact rates dL0/dt at
    each reached sample, the branch check of each step between reached samples, and (``sag_cost``)
    where straight-cable lengths put the end-effector (``sagcost``). ``say``: a progress callback."""
    settings = settings or InverseSettings()
    obj = settings.objective if objective is None else objective
    solver = solver or InverseSolver(robot, settings)
    # Along a path the redundancy must follow its branch, not jump to another one: a sample
    # warm-started from a reached neighbour keeps the branch it converges to (no global scan of the
    # family there); a first sample, or one after an unreachable stretch, gets the full strategy.
    follow = InverseSolver(robot, replace(solver.settings, global_search="never"))
    sag = None
    if sag_cost:
        from cdpm_nlp.straight.paper import SagCostSolver

        sag = sag_solver or SagCostSolver(robot, settings)
    rates_fn = _length_rates()
    k_all, n = len(samples), robot.n
    arr = _empty(k_all, n, samples.position.shape[1], sag_cost)
    arr["position"][:] = samples.position
    rate = np.full((k_all, n), np.nan)
    tracker = _tracker(follow, obj, k_all)
    prev, warm = None, None  # the last sample's result; its warm start (or the C step's state)
    progress = _Progress(say, k_all)
    t_start = time.perf_counter()
    k = 0
    while k < k_all:
        if tracker is not None and tracker.loaded:  # the C step from the last certified answer
            k = _tracked(tracker, arr, rate, samples, k)
            progress(k)
            check_interrupted()
            if k == k_all:
                break
            warm = tracker.warm()
        t0 = time.perf_counter()
        target = samples.position[k]
        chained = prev is not None and prev.reached
        used = follow if chained else solver
        res = used.solve(target, objective=obj, warm=warm if chained else None, required=False)
        _record(arr, k, res)
        if res.reached:
            if rates_fn is not None:
                r = rates_fn(used, res, samples.velocity[k])
                if r is not None:
                    rate[k] = r
        prev, warm = res, res.warm
        if tracker is not None:
            tracker.load(res)
        arr["sample_time"][k] = time.perf_counter() - t0
        k += 1
        progress(k)
        check_interrupted()
    if sag is not None:
        sag_column(arr, lambda ok: sag.along(samples.position[ok]), say)
    wall = time.perf_counter() - t_start
    run = PathRun(**arr, wall_time=wall, name=name, source=source, spec=spec, samples=samples, objective=obj,
                  lambda_max=settings.lambda_max, rate_hz=rate_hz, rate=rate)
    _check_branches(run)
    return run


def _tracker(solver: InverseSolver, objective: str, samples: int):
    """The C step for a chain of ``samples`` samples (``ctrack``), or None (too short, switched off)."""
    from cdpm_nlp.export import ctrack

    if samples < ctrack.MIN_SAMPLES or not ctrack.enabled():
        return None
    lm, obj, fx = solver._arguments(None, objective, None)
    return ctrack.Tracker(solver, obj, lm, fx)


def _tracked(tracker, arr: dict, rate: np.ndarray, samples: PathSamples, k: int) -> int:
    """Samples k, k+1, ... by the C step from the tracker's state, as far as it certifies them and
    their independent check holds; recorded with their rates. Returns the next sample to solve."""
    t0 = time.perf_counter()
    pos = samples.position[k:]
    rec = tracker.run(pos)
    ok = tracker.check(rec, pos)
    m = rec.size if ok.all() else int(np.argmin(ok))
    tracker.keep(rec, m)
    if not m:
        return k
    rec = rec[:m]
    sl = slice(k, k + m)
    H, V, L0 = rec["H"], rec["V"], rec["L0"]
    w = tracker.robot.weight_per_length
    d = pos[:m, None, :] - tracker.robot.anchors[None]
    arr["status"][sl] = "reached"
    arr["method"][sl] = ["c-newton"] * m
    arr["L0"][sl], arr["H"][sl], arr["V"][sl] = L0, H, V
    arr["tension_end"][sl] = np.hypot(H, w * L0 - V)
    arr["tension_anchor"][sl] = np.hypot(H, V)
    arr["lam"][sl] = L0 / np.hypot(d[..., 0], d[..., 1])
    rate[sl] = tracker.rates(rec, pos, samples.velocity[k:])
    arr["sample_time"][sl] = (time.perf_counter() - t0) / m
    return k + m


def sag_column(arr: dict, costs_of, say=None) -> None:
    """The straight-cable comparison (``sag_error``) of the reached samples, all at once:
    ``costs_of(indices)`` gives their costs (an ``along`` of a sag cost solver: no sample depends
    on another); its time is shared among them in ``sample_time``, the reason of each NaN goes to
    ``sag_reason``; ``say``: a progress line first."""
    ok = np.flatnonzero(arr["status"] == "reached")
    if not ok.size:
        return
    if say is not None:
        say(f"  straight-cable comparison of the {ok.size} reached samples...")
    t0 = time.perf_counter()
    costs = costs_of(ok)
    arr["sag_error"][ok] = [c.error for c in costs]
    for k, c in zip(ok, costs):
        arr["sag_reason"][k] = "" if math.isfinite(c.error) else (c.reason or "not computed")
    arr["sample_time"][ok] += (time.perf_counter() - t0) / ok.size
    check_interrupted()


def _check_branches(run: PathRun) -> None:
    K = run.status.size
    run.branch_jump = np.zeros(K, dtype=int)
    run.checked = np.zeros(K, dtype=bool)
    run.flagged = []
    ok = run.reached
    t = run.t
    for k in range(1, K):
        if not (ok[k] and ok[k - 1]):
            continue
        r0, r1 = run.rate[k - 1], run.rate[k]
        if not (np.all(np.isfinite(r0)) and np.all(np.isfinite(r1))):
            continue
        dt = float(t[k] - t[k - 1])
        dL0 = run.L0[k] - run.L0[k - 1]
        flag, resid, tol = branch_check(dt, dL0, r0, r1)
        run.checked[k] = True
        if flag:
            run.branch_jump[k] = 1
            bad = np.flatnonzero(np.abs(resid) > tol)
            run.flagged.append({"from_t_s": float(t[k - 1]), "to_t_s": float(t[k]), "sample": k,
                                "cables": [int(i) + 1 for i in bad],
                                "dL0_m": [float(dL0[i]) for i in bad],
                                "predicted_dL0_m": [float(0.5 * (r0[i] + r1[i]) * dt) for i in bad],
                                "residual_m": [float(resid[i]) for i in bad],
                                "tolerance_m": [float(tol[i]) for i in bad]})


# ---------------------------------------------------------------------------------------------- targets
WARM_RADIUS = 0.1  # of the robot's span: a target this close to the previous one starts from its answer


@dataclass
class TargetsRun(PointsRun):
    objective: str = "sum"
    lambda_max: float = 1.1


def solve_targets(robot: Robot, settings: InverseSettings | None, points: np.ndarray, *,
                  objective: str | None = None, lambda_max: float | None = None, fixed=None,
                  sag_cost: bool = True, say=None) -> TargetsRun:
    """Independent targets (rows of ``points``), each solved on its own; a target within
    WARM_RADIUS * span of the previous reached one starts from that answer (``warm``), which only
    speeds the solve up (the optimum does not depend on the start: the inverse solver still tries
    the DK start when the warm one fails)."""
    settings = settings or InverseSettings()
    solver = InverseSolver(robot, settings)
    obj = settings.objective if objective is None else objective
    lm = settings.lambda_max if lambda_max is None else lambda_max
    sag = None
    if sag_cost:
        from cdpm_nlp.straight.paper import SagCostSolver

        sag = SagCostSolver(robot, settings)
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2:
        raise UsageError("targets: must be rows of (x, y)")
    K = points.shape[0]
    arr = _empty(K, robot.n, points.shape[1], sag_cost)
    arr["position"][:] = points
    prev, prev_t = None, None
    radius = WARM_RADIUS * robot.span
    progress = _Progress(say, K, "targets")
    t_start = time.perf_counter()
    for k in range(K):
        t0 = time.perf_counter()
        near = prev is not None and prev.reached and float(np.linalg.norm(points[k] - prev_t)) <= radius
        res = solver.solve(points[k], objective=obj, lambda_max=lm, fixed=fixed,
                           warm=prev.warm if near else None, required=False)
        _record(arr, k, res)
        if res.reached:
            prev, prev_t = res, points[k]
        arr["sample_time"][k] = time.perf_counter() - t0
        progress(k + 1)
        check_interrupted()
    if sag is not None:
        sag_column(arr, lambda ok: sag.along(points[ok]))
    return TargetsRun(**arr, wall_time=time.perf_counter() - t_start, objective=obj, lambda_max=lm)


def exit_status(counts: dict) -> str:
    """'failed' if any sample failed, else 'unreachable' if any was unreachable, else 'reached'."""
    return "failed" if counts.get("failed") else "unreachable" if counts.get("unreachable") else "reached"


__all__ = ["BRANCH_RULE", "JUMP_FACTOR", "JUMP_FLOOR_M", "PathRun", "PointsRun", "TargetsRun", "branch_check",
           "exit_status", "solve_path", "solve_targets", "stretches"]
