"""The record of a solved path or list of targets, one type each for every robot kind, built by the
planar point mass's strategy (``paths.follow``) and the general one (``paths.pose``,
``paths.pose_targets``): the per-sample arrays (``PointsRun``; a point mass's orientation columns
empty), a path (``PathRun``) and a list of independent targets (``TargetsRun``); the unreachable
(or failed) stretches, the branch check, the straight-cable column and the progress line of a solve.

**Branch check.** The inverse problem has an (n - 2)-dimensional family of solutions, and the
optimum may jump between branches of it (a winch would have to jump with it). With the exact rates
r = dL0/dt at both ends of a step (``inverse.rates.length_rates``), a smooth step obeys the
trapezoidal rule

    dL0 = L0(t_k) - L0(t_k-1) = (r_k-1 + r_k) dt / 2 + O(dt^3 L0'''),

and where L0(t) has a kink inside the step (a bound becoming active, a polyline corner, a jump of
the profile's acceleration) the residual is at most |r_k - r_k-1| dt / 2 (the rate jumps once).
A step is flagged when, for some cable,

    |dL0 - (r_k-1 + r_k) dt / 2| > max(JUMP_FLOOR_M, JUMP_FACTOR |r_k - r_k-1| dt / 2, SMOOTH_FACTOR dt^3 B / 12),

with JUMP_FLOOR_M = 1e-6 m (well above the solver's precision, 1e-9 m and better), JUMP_FACTOR =
10 (a margin of 10 over the largest residual a single kink can cause), SMOOTH_FACTOR = 2 on
dt^3 B / 12 in place of JUMP_FACTOR (B is a bound already), and B a bound on the third
derivative of a smooth L0(t) from the step's speed v and acceleration a (from the velocities at
its ends) and the cable's length L: for L = |p - anchor|, |L0'''| <= |p'''| + 3 |v| |a| / L +
3 |v|^3 / L^2, with |p'''| ~ |a|^2 / |v| (the turning of a curved path). A fast path's smooth
O(dt^3) term is so never taken for a jump, while a jump between branches changes L0 by an amount
that does not shrink with dt. A step at whose ends a rate is not defined (``length_rates``
returns None: no certified regular active set) cannot be checked by the rule. The trackers
re-walk such steps, and the flagged ones, in substeps (``paths.seams``): a step found connected
is counted as joined and never flagged; an unavoidable jump of the optimum is listed in ``jumps``
(where, how large, the winch rate it needs) and flagged; what remains is "unchecked".
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from cdpm_nlp.model.paths import PathSamples, PathSpec
from cdpm_nlp.compiled.status import check_interrupted

JUMP_FLOOR_M = 1e-6  # m
JUMP_FACTOR = 10.0
SMOOTH_FACTOR = 2.0  # on the bound of a smooth step's residual (itself an upper bound)
STATUSES = ("reached", "unreachable", "failed")
BRANCH_RULE = (f"step k-1 -> k flagged when |dL0_i - (r_i(k-1) + r_i(k)) dt / 2| > max({JUMP_FLOOR_M:g} m, "
               f"{JUMP_FACTOR:g} |r_i(k) - r_i(k-1)| dt / 2, {SMOOTH_FACTOR:g} dt^3 B_i / 12) for some cable i, r = exact "
               "dL0/dt, B_i = |a|^2/|v| + 3|v||a|/L_i + 3|v|^3/L_i^2 (a bound on a smooth third derivative); a "
               "step that fails the rule or has an undefined rate is re-walked in substeps: joined (connected) "
               "or an unavoidable jump")
CONFIGURATIONS = 5  # cable configurations drawn along the path


def branch_check(dt: float, dL0: np.ndarray, r_prev: np.ndarray, r_now: np.ndarray, lengths=None,
                 v_prev=None, v_now=None):
    """The branch check of one step (module docstring): (flag, residual [m], tolerance [m]) per
    cable; ``lengths`` (n,) [m] and the velocities at the step's ends [m/s] give the smooth bound
    (without them, the kink term and the floor only)."""
    flag, resid, tol, _ = _branch_check(dt, dL0, r_prev, r_now, lengths, v_prev, v_now)
    return flag, resid, tol


def _branch_check(dt, dL0, r_prev, r_now, lengths=None, v_prev=None, v_now=None):
    """``branch_check`` and whether the step is smooth: its residual within the smooth part of the
    tolerance (the floor and the dt^3 bound), not the kink term."""
    flag, resid, tol, smooth = steps_check(np.atleast_1d(dt), dL0[None], r_prev[None], r_now[None],
                                           None if lengths is None else np.asarray(lengths)[None],
                                           None if v_prev is None else np.asarray(v_prev)[None],
                                           None if v_now is None else np.asarray(v_now)[None])
    return bool(flag[0]), resid[0], tol[0], bool(smooth[0])


def steps_check(dt, dL0, r_prev, r_now, lengths=None, v_prev=None, v_now=None):
    """``_branch_check`` of m steps at once (rows; dt (m,)): flags (m,), residuals and tolerances
    (m, n), smooth (m,)."""
    dt = np.asarray(dt, dtype=float)[:, None]
    resid = dL0 - 0.5 * (r_prev + r_now) * dt
    smooth = np.full(resid.shape, JUMP_FLOOR_M)
    if lengths is not None and v_prev is not None and v_now is not None:
        v = np.fmax(np.linalg.norm(v_prev, axis=1), np.linalg.norm(v_now, axis=1))[:, None]
        a = np.linalg.norm(np.asarray(v_now, dtype=float) - np.asarray(v_prev, dtype=float), axis=1)[:, None] / dt
        L = np.asarray(lengths, dtype=float)
        third = a * a / np.fmax(np.fmax(v, a * dt), 1e-300) + 3 * v * a / L + 3 * v**3 / L**2
        smooth = np.maximum(smooth, SMOOTH_FACTOR * dt**3 * third / 12)
    tol = np.maximum(smooth, JUMP_FACTOR * 0.5 * np.abs(r_now - r_prev) * dt)
    return np.any(np.abs(resid) > tol, axis=1), resid, tol, np.all(np.abs(resid) <= smooth, axis=1)


def step_check(arr: dict, rate: np.ndarray, samples: PathSamples, k: int):
    """(flag, residual, tolerance, smooth) of step k-1 -> k of a tracker's arrays (``_branch_check``),
    or None where a rate is undefined. A step that is not smooth (a kink, or worse) is re-walked."""
    r0, r1 = rate[k - 1], rate[k]
    if not (np.all(np.isfinite(r0)) and np.all(np.isfinite(r1))):
        return None
    L = arr["L0"]
    return _branch_check(float(samples.t[k] - samples.t[k - 1]), L[k] - L[k - 1], r0, r1,
                         np.fmin(L[k], L[k - 1]), samples.velocity[k - 1], samples.velocity[k])


@dataclass
class PointsRun:
    """Per sample (k of them) and cable (n): arrays in SI units, NaN where there is no number
    (a sample not reached; a rate not defined; a sag cost that could not be computed). ``angles``
    (k, n_angles) [rad]: a rigid platform's orientation (the solution's where reached, else the
    commanded one, NaN for a free orientation); (k, 0) for a point mass."""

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
    angles: np.ndarray | None = None  # (k, n_angles) rad; (k, 0) for a point mass
    objective: str = "sum"
    lambda_max: float = 1.1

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
    """A solved path of any robot kind: the PointsRun arrays plus times, rates and the branch
    check; ``shown``: a few reached samples' answers for the figure (None: the figure picks them
    from the arrays, ``reports.path``); ``free``: the orientation was the solver's (from
    equilibrium or ``free_orientation``; False for a point mass)."""

    name: str = ""
    source: str = "scenario"  # or the CSV file it was read from
    spec: PathSpec | None = None
    samples: PathSamples | None = None
    rate_hz: float | None = None
    rate: np.ndarray | None = None  # (k, n) m/s, NaN where undefined
    branch_jump: np.ndarray | None = None  # (k,) 1 where the step into sample k is flagged
    checked: np.ndarray | None = None  # (k,) the step into sample k was checked
    flagged: list[dict] = field(default_factory=list)
    joined: np.ndarray | None = None  # (k,) the step into sample k was re-walked in substeps: connected
    jumps: list[dict] = field(default_factory=list)  # unavoidable jumps of the optimum (paths.seams)
    shown: list | None = None  # inverse answers at up to CONFIGURATIONS samples
    free: bool = False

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
        return np.flatnonzero(both & ~self.checked[1:] & ~self.joined[1:]) + 1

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
            "jumps": self.jumps,
            "checked_steps": int(np.sum(self.checked)),
            "joined_steps": int(np.sum(self.joined)),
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


@dataclass
class TargetsRun(PointsRun):
    """Independent targets of any robot kind, each solved on its own: the PointsRun arrays, and
    (where the strategy keeps them) the inverse answers and sag costs per target."""

    results: list | None = None  # the inverse answer per target
    costs: list | None = None  # the sag cost per target, with the sag cost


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


def _empty(k: int, n: int, dim: int, sag: bool, n_angles: int = 0) -> dict:
    nan = lambda *s: np.full(s, np.nan)  # noqa: E731
    return dict(n=n, position=nan(k, dim), status=np.array(["failed"] * k, dtype=object), reason=[""] * k,
                required_lambda=nan(k), L0=nan(k, n), H=nan(k, n), V=nan(k, n), tension_end=nan(k, n),
                tension_anchor=nan(k, n), lam=nan(k, n), sag_error=nan(k) if sag else None, method=[""] * k,
                sample_time=np.zeros(k), optimal=np.ones(k, dtype=bool), sag_reason=[""] * k if sag else None,
                angles=nan(k, n_angles))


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
    if run.joined is None:
        run.joined = np.zeros(K, dtype=bool)
    run.flagged = []
    ok = run.reached
    t = run.t
    jumps = {j["sample"]: j for j in run.jumps}
    for k, j in jumps.items():  # a sample jumped into and out of: an optimum on no branch of its neighbours
        if k + 1 in jumps and run.rate is not None:
            run.rate[k] = np.nan
            j["isolated_sample_t_s"] = float(t[k])
            j["note"] = (f"the optimum at t = {float(t[k]):.6g} s lies on no branch of its neighbours (a jump "
                         "into it and one out of it): its rate dL0/dt is not reported")
    vel = run.samples.velocity
    r = run.rate
    both = ok[1:] & ok[:-1] & np.all(np.isfinite(r[1:]), axis=1) & np.all(np.isfinite(r[:-1]), axis=1)
    dt, dL0 = np.diff(t), np.diff(run.L0, axis=0)
    with np.errstate(invalid="ignore"):
        flags, resid, tol, _ = steps_check(dt, dL0, r[:-1], r[1:], np.fmin(run.L0[1:], run.L0[:-1]), vel[:-1],
                                           vel[1:])
    for k in range(1, K):
        if not (ok[k] and ok[k - 1]):
            continue
        jump = jumps.get(k)
        if jump is not None:  # an unavoidable jump (paths.seams): flagged with its size
            run.branch_jump[k] = run.checked[k] = 1
            run.flagged.append({"from_t_s": float(t[k - 1]), "to_t_s": float(t[k]), "sample": k,
                                "cables": jump["cables"], "dL0_m": jump["jump_m"], "unavoidable": True,
                                "required_rate_m_per_s": jump["required_rate_m_per_s"]})
            continue
        if run.joined[k] or not both[k - 1]:
            continue
        run.checked[k] = True
        if flags[k - 1]:
            run.branch_jump[k] = 1
            bad = np.flatnonzero(np.abs(resid[k - 1]) > tol[k - 1])
            r0, r1 = r[k - 1], r[k]
            run.flagged.append({"from_t_s": float(t[k - 1]), "to_t_s": float(t[k]), "sample": k,
                                "cables": [int(i) + 1 for i in bad],
                                "dL0_m": [float(dL0[k - 1, i]) for i in bad],
                                "predicted_dL0_m": [float(0.5 * (r0[i] + r1[i]) * dt[k - 1]) for i in bad],
                                "residual_m": [float(resid[k - 1, i]) for i in bad],
                                "tolerance_m": [float(tol[k - 1, i]) for i in bad]})

def exit_status(counts: dict) -> str:
    """'failed' if any sample failed, else 'unreachable' if any was unreachable, else 'reached'."""
    return "failed" if counts.get("failed") else "unreachable" if counts.get("unreachable") else "reached"


__all__ = ["BRANCH_RULE", "JUMP_FACTOR", "JUMP_FLOOR_M", "PathRun", "PointsRun", "TargetsRun", "branch_check",
           "exit_status", "stretches"]
