"""Paths for winch control of a body robot (spatial, rigid platform): every sample solved from the
previous one (the active-set Newton fast path of ``inverse.pose``), the exact rates dL0/dt
(``inverse.pose_rates``), the branch check and the unreachable stretches of ``paths.run``, and what
ignoring sag costs (``straight.solver``) along the way. Each step that is not smooth by the branch
rule is re-walked (``paths.seams.join``: connected, or an unavoidable jump); at a jump, and every
CHECK_EVERY samples, the sample is held against a one-off solve of its pose, and a better one-off
answer is walked back over the samples since the last check to where it overtakes. The run is a
``paths.run.PathRun``, as the planar point mass's (with the platform's angles and a few samples'
answers for the figure).
"""
from __future__ import annotations

import time

import numpy as np

from cdpm_nlp.model.robot import Robot
from cdpm_nlp.inverse.pose import BodyInverse
from cdpm_nlp.inverse.pose_rates import pose_rates
from cdpm_nlp.straight.solver import SagCostSolver
from cdpm_nlp.paths.run import (CONFIGURATIONS, PathRun, _check_branches, _empty, _Progress, _record, sag_column,
                              step_check)
from cdpm_nlp.paths.seams import VALUE_REL, hermite, join, objective_values
from cdpm_nlp.model.paths import PathSamples, PathSpec, velocities
from cdpm_nlp.model.settings import InverseSettings
from cdpm_nlp.compiled.status import check_interrupted


def solve_body_path(robot: Robot, settings: InverseSettings | None, samples: PathSamples,
                    angles: np.ndarray | None = None, *, name: str = "path", source: str = "scenario",
                    spec: PathSpec | None = None, objective: str | None = None, sag_cost: bool = True,
                    rate_hz: float | None = None, free_orientation: bool = False,
                    orientation_bound: float | None = None, compiled: bool = True, say=None) -> PathRun:
    """Solve every sample in order. ``angles`` (k, n_angles) [rad]: the commanded orientation per
    sample (None: zero, or free where the robot's orientation follows from equilibrium or with
    ``free_orientation``); its rates are estimated from the samples like a CSV path's velocities.
    ``compiled``: the Newton functions compiled (``BodyInverse``; a few seconds once per shape)."""
    settings = settings or InverseSettings()
    obj = settings.objective if objective is None else objective
    solver = BodyInverse(robot, settings, compiled=compiled)
    K, n, na = len(samples), robot.n, robot.n_angles
    free = bool(robot.rigid and (free_orientation or robot.orientation_from_equilibrium))
    sag = SagCostSolver(robot, settings, compiled=compiled, free_orientation=free,
                        orientation_bound=orientation_bound) if sag_cost else None
    cmd = None if angles is None or free else np.asarray(angles, dtype=float).reshape(K, na)
    omega = None if cmd is None else velocities(samples.t, cmd)
    arr = _empty(K, n, samples.position.shape[1], sag_cost, na)
    arr["position"][:] = samples.position
    rate = np.full((K, n), np.nan)
    ang_out = arr["angles"]
    picks = set(np.unique(np.round(np.linspace(0, K - 1, min(CONFIGURATIONS, K))).astype(int)).tolist())
    shown: dict[int, object] = {}
    answers: dict[int, object] = {}  # the reached answers since the last one-off check
    joined = np.zeros(K, dtype=bool)
    jumps: list[dict] = []
    last_check, prev = -1, None

    def solve(k, warm=None, previous=None, local=False):
        return solver.solve(samples.position[k], None if cmd is None else cmd[k], objective=obj, warm=warm,
                            previous=previous, free_orientation=free, orientation_bound=orientation_bound,
                            local=local)

    def put(k, res):
        _record(arr, k, res)
        rate[k] = np.nan
        if na and not res.reached and not free:
            ang_out[k] = 0.0 if cmd is None else cmd[k]
        if res.reached:
            answers[k] = res
            if na:
                ang_out[k] = res.angles
            rates = pose_rates(solver, res, samples.velocity[k], None if omega is None else omega[k])
            if rates is not None:
                rate[k] = rates[0]
            if k in picks:
                shown[k] = res

    def rate_at(k):
        def at(ans, s):
            _, v, _, w = _between(samples, cmd, omega, k, s)
            out = pose_rates(solver, ans, v, w)
            return None if out is None else out[0]
        return at

    def seam(k, A, B):
        out = join(lambda ans, s: _along(samples, cmd, omega, k, ans, s, solver, obj, free, orientation_bound),
                   lambda ans: _value(obj, ans), _lengths, A, B, float(samples.t[k - 1]), float(samples.t[k]),
                   (rate[k - 1].copy(), rate[k].copy(), rate_at(k)))
        if out.answer is not B:
            put(k, out.answer)
        joined[k] = out.jump is None
        if out.jump is not None:
            jumps.append({**out.jump, "sample": k})

    progress = _Progress(say, K)
    t_start = time.perf_counter()
    for k in range(K):
        t0 = time.perf_counter()
        chained = prev is not None and prev.reached
        res = solve(k, prev if chained else None, answers.get(k - 2) if chained else None)
        put(k, res)
        if not chained:
            last_check = k
            answers = {k: res} if res.reached else {}
        elif res.reached:
            chk = step_check(arr, rate, samples, k)
            rough = chk is None or not chk[3]
            if rough:  # re-walked: connected, or a jump (then to be held against the one-off)
                seam(k, prev, res)
                res = answers[k]
            if (rough and not joined[k]) or k - last_check >= CHECK_EVERY:
                one = solve(k)  # the one-off optimum of this pose
                if one.reached and _better(obj, one, res):
                    # the optimum is on another branch: walk that branch back over the samples since
                    # the last check while it beats them, then join the step where it starts to
                    j, cur = k, one
                    put(k, one)
                    while j - 1 > last_check and j - 1 in answers:
                        c = solve(j - 1, cur, local=True)
                        if not (c.reached and _better(obj, c, answers[j - 1])):
                            break
                        put(j - 1, c)
                        j, cur = j - 1, c
                    joined[j:k + 1] = False
                    jumps[:] = [x for x in jumps if x["sample"] < j]
                    if j - 1 in answers:
                        seam(j, answers[j - 1], answers[j])
                last_check = k
                answers = {i: answers[i] for i in (k - 1, k) if i in answers}
        prev = answers.get(k, res)
        arr["sample_time"][k] = time.perf_counter() - t0
        progress(k + 1)
        check_interrupted()
    if sag is not None:  # the reached samples' straight-cable comparison at once
        sag_column(arr, lambda ok: sag.along(samples.position[ok], None if cmd is None else cmd[ok]), say)
    run = PathRun(**arr, wall_time=time.perf_counter() - t_start, name=name, source=source, spec=spec,
                  samples=samples, objective=obj, lambda_max=settings.lambda_max, rate_hz=rate_hz, rate=rate,
                  shown=[shown[k] for k in sorted(shown)], free=free, joined=joined, jumps=jumps)
    _check_branches(run)
    return run


CHECK_EVERY = 50  # samples between two one-off solves along a smooth stretch (and at every seam that jumps)


def _value(obj: str, res) -> float:
    c = res.cables
    return float(objective_values(obj, np.array([x.aspect_ratio for x in c]), np.array([x.tension_end for x in c]),
                                  np.array([x.tension_anchor for x in c]))[0])


def _better(obj: str, a, b) -> bool:
    """Is answer a better than b by more than VALUE_REL?"""
    va, vb = _value(obj, a), _value(obj, b)
    return va < vb - VALUE_REL * abs(vb)


def _lengths(res) -> np.ndarray:
    return np.array([x.L0 for x in res.cables])


def _between(samples: PathSamples, cmd, omega, k: int, s: float):
    """(position, velocity, angles, angle rates) a fraction s through step k-1 -> k on the cubic
    Hermite curves of the samples (``paths.seams.hermite``; angles None without commanded ones)."""
    dt = float(samples.t[k] - samples.t[k - 1])
    p, v = hermite(samples.position[k - 1], samples.velocity[k - 1], samples.position[k], samples.velocity[k], dt, s)
    if cmd is None:
        return p, v, None, None
    a, w = hermite(cmd[k - 1], omega[k - 1], cmd[k], omega[k], dt, s)
    return p, v, a, w


def _along(samples: PathSamples, cmd, omega, k: int, ans, s: float, solver, obj, free, bound):
    """A local solve from ``ans`` at the pose a fraction s of the way from sample k-1 to k."""
    p, _, a, _ = _between(samples, cmd, omega, k, s)
    return solver.solve(p, a, objective=obj, warm=ans, free_orientation=free, orientation_bound=bound, local=True)
