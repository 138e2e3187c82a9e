"""Solving a path for winch control (planar point mass): each sample the one-off optimum of its
target, tracked from the previous one; the exact length rates dL0/dt; the seams where the
optimum's branch changes (``paths.seams``); the unreachable (or failed) stretches; and lists of
independent targets (``ik --targets``). The run records and the branch check are in ``paths.run``.

Each sample k is a local solve from the previous answer (the exported C step over smooth stretches,
``export.ctrack``, else ``InverseSolver.solve`` with ``global_search: never``); where that answer
may not be the global optimum (``FamilySeeds.risky``) the family is scanned along the stretch
(``paths.rivals``) and a better branch is walked back to the sample where it overtakes; a sample
after one not reached gets the full strategy. Every step that is not smooth by the branch rule is
re-walked (``paths.seams.join``): connected, or an unavoidable jump with its place, size and the
winch rate it needs. Nothing stops at an unreachable sample: every sample is solved, and the
stretches of consecutive samples that were not reached are reported with their times and reason.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from cdpm_nlp.errors import UsageError
from cdpm_nlp.inverse.scan import InverseSolver
from cdpm_nlp.model.paths import PathSamples, PathSpec
from cdpm_nlp.model.settings import InverseSettings
from cdpm_nlp.model.robot import Robot
from cdpm_nlp.compiled.status import check_interrupted
from cdpm_nlp.inverse.result import WarmStart
from cdpm_nlp.paths.run import (PathRun, TargetsRun, _check_branches, _empty, _Progress, _record, sag_column,
                              step_check, steps_check)
from cdpm_nlp.paths.rivals import Rivals
from cdpm_nlp.paths.seams import VALUE_REL, hermite, join, objective_values


def _length_rates():
    """inverse.rates.length_rates, or None when this build does not have it."""
    try:
        from cdpm_nlp.inverse.rates import length_rates
    except ImportError:  # pragma: no cover - shipped with the package
        return None
    return length_rates


def solve_path(robot: Robot, settings: InverseSettings | None, samples: PathSamples, *, name: str = "path",
               source: str = "scenario", spec: PathSpec | None = None, objective: str | None = None,
               sag_cost: bool = True, rate_hz: float | None = None, say=None,
               solver: InverseSolver | None = None, sag_solver=None) -> PathRun:
    """Solve every sample of ``samples`` in order (each the solver's optimum, started from the
    previous answer), with the exact rates dL0/dt at each reached sample, the seams of the steps
    that the branch check does not pass (``paths.seams``) and (``sag_cost``) where straight-cable
    lengths put the end-effector (``straight.solver``). ``say``: a progress callback."""
    settings = settings or InverseSettings()
    obj = settings.objective if objective is None else objective
    solver = solver or InverseSolver(robot, settings)
    # Each sample is the solver's own answer from the previous one: the local solve from it, and
    # where that may not be the global optimum (``FamilySeeds.risky``: near a vertical or a tension
    # floor) the scan of the family too. A step the branch check does not pass is re-walked by
    # local solves alone (``follow``) to tell a connected step from an unavoidable jump.
    follow = InverseSolver(robot, replace(solver.settings, global_search="never"))
    sag = None
    if sag_cost:
        from cdpm_nlp.straight.solver import SagCostSolver

        sag = sag_solver or SagCostSolver(robot, settings)
    rates_fn = _length_rates()
    k_all, n = len(samples), robot.n
    arr = _empty(k_all, n, samples.position.shape[1], sag_cost)
    arr["position"][:] = samples.position
    rate = np.full((k_all, n), np.nan)
    joined = np.zeros(k_all, dtype=bool)
    jumps: list[dict] = []
    tracker = _tracker(follow, obj, k_all)
    lm, _, fx = solver._arguments(None, obj, None)
    tmin = solver.local.problem.data(samples.position[0], lm, obj, fx)["tmin"]
    rivals = Rivals(solver, follow, obj)
    prev = None  # the last sample's answer (an InverseResult, or a _Held state of the C step)

    def rates_of(used, res, k):
        rate[k] = np.nan
        if rates_fn is not None and res.reached:
            r = rates_fn(used, res, samples.velocity[k])
            rate[k] = np.nan if r is None else r

    def put(k, res):
        _record(arr, k, res)
        rates_of(follow, res, k)

    def rate_at(k):
        def at(ans, s):
            if rates_fn is None:
                return None
            return rates_fn(follow, ans, _between(samples, k, s)[1])
        return at

    def seam(k, A, B):
        out = _join(follow, obj, robot, samples, A, B, k, (rate[k - 1].copy(), rate[k].copy(), rate_at(k)))
        if out.answer is not B:
            put(k, out.answer)
        joined[k] = out.jump is None
        if out.jump is not None:
            jumps.append({**out.jump, "sample": k})
        return out.answer

    progress = _Progress(say, k_all)
    t_start = time.perf_counter()
    k = 0
    while k < k_all:
        if tracker is not None and tracker.loaded:  # the C step from the last certified answer
            while True:  # in chunks: a stretch that ends soon costs no C steps past its end
                start = k
                k = _tracked(tracker, arr, rate, samples, k, solver.family, tmin, rivals)
                if k - start < TRACK_CHUNK or k == k_all:
                    break
            progress(k)
            check_interrupted()
            if k == k_all:
                break
            if arr["method"][k - 1] == "c-newton":
                prev = _Held(tracker.warm(), samples.position[k - 1])
        t0 = time.perf_counter()
        target = samples.position[k]
        chained = prev is not None and prev.reached
        res = follow.solve(target, objective=obj, warm=_warm(prev), required=False) if chained else None
        if res is None or not res.reached:  # the full strategy (it scans the family where risky)
            res = solver.solve(target, objective=obj, warm=_warm(prev) if chained else None, required=False)
            rivals.scanned(k, target)
        put(k, res)
        if chained and res.reached:
            risky = solver.family.risky_at(target, *res.raw, tmin)
            chk = step_check(arr, rate, samples, k)
            rough = chk is None or not chk[3]
            top = None
            if risky and (rough or rivals.due(k, target, True)):
                top, floor = rivals.scan(k, target, res)
            else:
                rivals.passed(risky)
            if top is not None:  # another branch is better here: since when (to the sample)?
                put(k, top)
                j = _walk_back(follow, rivals, obj, arr, samples, top, floor, k, put)
                joined[j:k + 1] = False
                jumps[:] = [x for x in jumps if x["sample"] < j]
                A = prev if j == k else _Raw(samples.position[j - 1], _raw(arr, j - 1))
                res = seam(j, A, _Raw(samples.position[j], _raw(arr, j)) if j < k else top)
                if j < k:
                    res = top
            elif rough:
                res = seam(k, prev, res)
        prev = res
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
                  lambda_max=settings.lambda_max, rate_hz=rate_hz, rate=rate, joined=joined, jumps=jumps)
    _check_branches(run)
    return run


@dataclass(frozen=True)
class _Held:
    """The C step's last certified state, as an answer to continue from (``paths.seams``)."""

    warm: WarmStart
    target: np.ndarray
    reached: bool = True

    @property
    def raw(self):
        return self.warm.raw


@dataclass(frozen=True)
class _Raw:
    """A recorded sample's solution (H, V, L0), as an answer to continue from."""

    target: np.ndarray
    raw: tuple
    warm: None = None
    reached: bool = True


def _raw(arr: dict, k: int) -> tuple:
    return arr["H"][k].copy(), arr["V"][k].copy(), arr["L0"][k].copy()


def _warm(ans):
    return ans.warm if ans.warm is not None else ans.raw


def _walk_back(follow: InverseSolver, rivals, obj: str, arr: dict, samples: PathSamples, top, floor: int, k: int,
               put) -> int:
    """The rival ``top`` (better at sample k) continued back by local solves over samples k-1, k-2,
    ... (not below ``floor``, the last scan) while it beats what they recorded; those re-recorded
    (``put``). Returns the first sample of the rival's stretch."""
    j, cur = k, top
    while j - 1 > floor and arr["status"][j - 1] == "reached":
        p = samples.position[j - 1]
        c = follow.solve(p, objective=obj, warm=_warm(cur), required=False)
        was = rivals.value(p, _raw(arr, j - 1))
        if not (c.reached and rivals.value(p, c.raw) < was - VALUE_REL * abs(was)):
            break
        put(j - 1, c)
        j, cur = j - 1, c
    return j


def _between(samples: PathSamples, k: int, s: float):
    """(position, velocity) a fraction s through step k-1 -> k (``paths.seams.hermite``)."""
    return hermite(samples.position[k - 1], samples.velocity[k - 1], samples.position[k], samples.velocity[k],
                   float(samples.t[k] - samples.t[k - 1]), s)


def _join(follow: InverseSolver, obj: str, robot: Robot, samples: PathSamples, A, B, k: int, rates=None):
    """``paths.seams.join`` of samples k-1 (answer A) and k (B) by local solves along the chord."""
    def cont(ans, s):
        return follow.solve(_between(samples, k, s)[0], objective=obj, warm=_warm(ans), required=False)

    def value(ans):
        H, V, L0 = ans.raw
        d = np.asarray(ans.target, dtype=float) - robot.anchors
        wl = robot.weight_per_length * L0
        return float(objective_values(obj, L0 / np.hypot(d[:, 0], d[:, 1]), np.hypot(H, wl - V),
                                      np.hypot(H, V))[0])

    return join(cont, value, lambda ans: np.asarray(ans.raw[2], dtype=float), A, B,
                float(samples.t[k - 1]), float(samples.t[k]), rates)


def _tracker(solver: InverseSolver, objective: str, samples: int):
    """The C step for a chain of ``samples`` samples (``export.ctrack``), or None (too short, switched off)."""
    from cdpm_nlp.export import ctrack

    if samples < ctrack.MIN_SAMPLES or not ctrack.enabled():
        return None
    lm, obj, fx = solver._arguments(None, objective, None)
    return ctrack.Tracker(solver, obj, lm, fx)


TRACK_CHUNK = 64  # samples per call of the C step


def _tracked(tracker, arr: dict, rate: np.ndarray, samples: PathSamples, k: int, family, tmin, rivals) -> int:
    """Samples k, k+1, ... by the C step from the tracker's state, as far as it certifies them,
    their independent check holds, no scan of the family is due (``rivals.first_due``) and each
    step is smooth (``paths.run.step_check``); recorded with their rates. Returns the next sample
    to solve."""
    t0 = time.perf_counter()
    pos = samples.position[k:k + TRACK_CHUNK]
    rec = tracker.run(pos)
    ok = tracker.check(rec, pos)
    m = rec.size if ok.all() else int(np.argmin(ok))
    if m:
        H, V, L0 = rec["H"][:m], rec["V"][:m], rec["L0"][:m]
        m = rivals.first_due(k, pos[:m], family.risky_many(pos[:m], H, V, L0, tmin))
    if m:
        rt = tracker.rates(rec[:m], pos, samples.velocity[k:])
        # (the tracker is loaded from a solved sample: k >= 1) rows i = sample k - 1 + i
        Lp, rp = np.vstack([arr["L0"][k - 1:k], rec["L0"][:m]]), np.vstack([rate[k - 1:k], rt])
        t, v = samples.t[k - 1:k + m], samples.velocity[k - 1:k + m]
        defined = np.all(np.isfinite(rp[:-1]), axis=1) & np.all(np.isfinite(rp[1:]), axis=1)
        smooth = steps_check(np.diff(t), np.diff(Lp, axis=0), rp[:-1], rp[1:], np.fmin(Lp[1:], Lp[:-1]),
                             v[:-1], v[1:])[3]
        good = defined & smooth
        m = m if good.all() else int(np.argmin(good))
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
    rate[sl] = rt[:m]
    arr["sample_time"][sl] = (time.perf_counter() - t0) / m
    return k + m


# ---------------------------------------------------------------------------------------------- targets
WARM_RADIUS = 0.1  # of the robot's span: a target this close to the previous one starts from its answer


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
        from cdpm_nlp.straight.solver import SagCostSolver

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


__all__ = ["solve_path", "solve_targets"]
