"""Sag-bounded inverse kinematics of a body robot: the solve strategy and the verdict.

Each target is solved by IPOPT from several starts (straight-cable statics at a few aspect ratios,
and the direct solution at lambda0, the paper's warm start); for 'max' also from the 'sum' answer.
A start's answer counts only after the independent re-evaluation (``statics.verify``) and a check of
every bound; the best verified answer is reported. When none is found within Lambda_max, the
min-max Lambda problem without the bound decides: its verified optimum above Lambda_max gives
``unreachable`` with that ``required_lambda`` (a multi-start local optimum: ``proof`` says so);
an optimum within the bound is a solution (reported, ``optimal: false``); no verified optimum is
``failed``.
"""
from __future__ import annotations

import itertools
import math
import time

import numpy as np

from cdpm_nlp.compiled import newton
from cdpm_nlp.model.robot import Robot
from cdpm_nlp.direct.pose import BodyDirect
from cdpm_nlp.inverse.pose_certificate import capped_cone_proof, certified_lambda_bound, fixed_cable_proof
from cdpm_nlp.inverse.pose_balance import STRICT, early_proof, strict_balance_proof
from cdpm_nlp.inverse.pose_proofs import cone_of_chords
from cdpm_nlp.inverse.pose_answer import BOUND_TOL, Answers, unreached
from cdpm_nlp.inverse.pose_newton import NewtonPath
from cdpm_nlp.inverse.pose_nlp import BodyProblemData, build, check_fixed
from cdpm_nlp.inverse.pose_seeds import predicted
from cdpm_nlp.inverse.result import InverseResult
from cdpm_nlp.statics.start import cable_guess, straight_tensions, structure_matrix
from cdpm_nlp.errors import UsageError
from cdpm_nlp.model.settings import OBJECTIVES, InverseSettings
from cdpm_nlp.compiled.status import IKStatus, SolverStatus, check_interrupted, from_ipopt

START_LAMBDAS = (1.001, 1.02, 1.1)
LIFTS = (1.05, 1.3)  # the sag bounds (times Lambda_max) of the required Lambda's continuation


def _proven(base: dict, why: str, proof: str, t0: float) -> InverseResult:
    """'unreachable' with no Lambda_max: an exact argument holds."""
    return InverseResult(IKStatus.UNREACHABLE, **base, reason=f"no Lambda_max reaches it: {why}", proof=proof,
                             solve_time=time.perf_counter() - t0, method="proof")


class BodyInverse(NewtonPath):
    """Inverse solver for one body robot and its settings; reuse it for many targets."""

    def __init__(self, robot: Robot, settings: InverseSettings | None = None, *, compiled: bool = False) -> None:
        """``compiled``: the Newton fast path's functions compiled to C (``compiled.jit``, quick flags: a few
        seconds once per robot shape, cached on disk), for loops of many warm solves (paths,
        sweeps); else CasADi's virtual machine evaluates them."""
        self.robot = robot
        self.compiled = compiled
        self.settings = settings or InverseSettings()
        self.data = BodyProblemData(robot, self.settings)
        self.answers = Answers(robot, self.data, compiled)
        self._memo: dict = {}
        self._kkts: dict = {}

    def _target(self, target, angles, free: bool):
        r = self.robot
        t = np.asarray(target, dtype=float).ravel()
        if t.size != r.dim or not np.all(np.isfinite(t)):
            raise UsageError(f"target: expected {r.dim} finite coordinates, got {list(t)}")
        if r.orientation_from_equilibrium and angles is not None and not free:
            raise UsageError("orientation: the orientation of this robot follows from equilibrium; give a position only")
        a = np.zeros(r.n_angles) if angles is None else np.asarray(angles, dtype=float).ravel()
        if a.size != r.n_angles or not np.all(np.isfinite(a)):
            raise UsageError(f"orientation: expected {r.n_angles} finite angles, got {a.size}")
        chord = np.linalg.norm(r.attachment_world(t, a) - r.anchors, axis=1)
        if np.any(chord <= 1e-12 * r.span):
            i = int(np.argmin(chord))
            raise UsageError(f"target: cable {i + 1}'s attachment point lies on its anchor")
        return t, a

    def solve(self, target, angles=None, *, lambda_max: float | None = None, objective: str | None = None,
              fixed=None, free_orientation: bool = False, orientation_bound: float | None = None,
              warm: InverseResult | None = None,
              previous: InverseResult | None = None, local: bool = False) -> InverseResult:
        """Lengths and tensions that put the platform at ``target`` [m] with ``angles`` [rad]
        (None: zero; ignored with a free orientation), within the sag bound. ``warm``: a reached
        answer at a neighbouring pose, tried first (continuation along a grid or a path);
        ``previous``: the answer before ``warm`` on a path, for a secant prediction of the start.
        ``local``: the solve from ``warm`` alone (a continuation of its branch: no other starts; not
        reached, 'failed', where it does not converge)."""
        r, st = self.robot, self.settings
        lam_max = st.lambda_max if lambda_max is None else float(lambda_max)
        obj = st.objective if objective is None else objective
        fx = check_fixed(st.fixed if fixed is None else fixed, r)
        free = bool(r.rigid and (free_orientation or r.orientation_from_equilibrium))
        t, a = self._target(target, angles, free)
        t0 = time.perf_counter()
        base = dict(target=tuple(float(v) for v in t), target_angles=a, lambda_max=lam_max, objective=obj,
                    fixed=fx, robot=r, free_orientation=free)
        seed = None if warm is None or not warm.reached else predicted(warm, previous, t, a)
        # the strict balance (about 1 ms) first in a one-off solve, where it spares a failing multistart;
        # after the seeded solve in a warm one (paths, sweeps); the capped certificates after the solves
        early = early_proof(r, t, a, free, self.data.tmax, strict=seed is None)
        if early is not None:
            return _proven(base, *early, t0)
        if local and seed is not None:
            cand = self._seeded(t, a, lam_max, obj, fx, free, orientation_bound, seed)
            if cand is not None and cand["status"] is SolverStatus.CONVERGED:
                return self.answers.reached(cand, base, t0, optimal=True)
            return InverseResult(IKStatus.FAILED, **base, reason="the local solve from the warm answer did not "
                                     "converge", solver_status=SolverStatus.ERROR,
                                     solve_time=time.perf_counter() - t0, method="seeded")
        best = self._best(t, a, lam_max, obj, fx, free, orientation_bound, seed)
        if best is not None:
            if seed is None and st.global_search == "always":  # the other objectives' answers as starts
                best = self._across(t, a, lam_max, obj, fx, free, orientation_bound, best)[0]
            return self.answers.reached(best, base, t0, optimal=True)
        check_interrupted()
        across = self._across(t, a, lam_max, obj, fx, free, orientation_bound)
        if across is not None:
            return self.answers.reached(across[0], base, t0, optimal=across[1])
        why = None if free or seed is None else strict_balance_proof(r, t, a)
        if why is not None:
            return _proven(base, why, STRICT, t0)
        why = None if free else capped_cone_proof(r, t, a, self.data.tmax, self.data.tmin)
        if why is not None:
            return _proven(base, why, "capped cone of chords (exact certificate)", t0)
        why = None if free else fixed_cable_proof(r, t, a, fx, self.data.tmin, self.data.tmax)
        if why is not None:
            return _proven(base, why, "prescribed cable's unique shape (exact)", t0)
        req = self._required(t, a, lam_max, fx, free, orientation_bound, seed)
        if seed is None and st.global_search == "always":
            req = (self._across(t, a, math.inf, "max", fx, free, orientation_bound, req) or (None,))[0]
        if req is not None and float(np.max(req["lam"])) <= lam_max * (1 + BOUND_TOL) and self.answers.within(req, lam_max):
            return self.answers.reached(req, base, t0, optimal=False)
        # no solution within the sag bound exists when the sag-bounded certificate holds (exact)
        cert = None if free or math.isinf(lam_max) else capped_cone_proof(r, t, a, self.data.tmax, self.data.tmin,
                                                                           lam_max)
        bound = None if req is not None or cert is None else certified_lambda_bound(
            r, t, a, self.data.tmax, self.data.tmin, lam_max)
        return unreached(base, req, cert, bound, self.answers.hint(lam_max), t0)

    def _starts(self, t, a, free: bool, lam_max: float = math.inf):
        """(h, V, L0, angles) starting points: straight statics at a few aspect ratios, then the DK's.
        Below Lambda = 1 (a bound that only stretched cables meet) first a pretensioned start: every
        cable at 0.999 Lambda_max, its tension at least the stretch that closes it, EA (1/Lambda - 1)."""
        r, st = self.robot, self.settings
        P = r.attachment_world(t, a)
        l = np.linalg.norm(P - r.anchors, axis=1)
        floor = max(st.min_tension_ratio, 1e-3) * r.weight
        if lam_max < 1.0:
            lam = 0.999 * lam_max
            pre = straight_tensions(r, t, a, max(floor, float(np.max(r.EA)) * (1.0 / lam - 1.0)))
            h, V = cable_guess(r, t, a, pre, lam * l)
            yield h, V, lam * l, a
        tens = straight_tensions(r, t, a, floor)
        for lam in (st.lambda0, *START_LAMBDAS):
            h, V = cable_guess(r, t, a, tens, lam * l)
            yield h, V, lam * l, a
        dk = self._dk_start(t, a, free)
        if dk is not None:
            yield dk

    def _dk_start(self, t, a, free: bool):
        """The DK's equilibrium at lambda0 times the chords (None if it has none), computed once per
        pose for every objective: IPOPT's equilibrium (no Newton), at hard targets a different
        basin than the straight starts', often the start that reaches (an unstable equilibrium is
        as good a start)."""
        r, st = self.robot, self.settings
        l = np.linalg.norm(r.attachment_world(t, a) - r.anchors, axis=1)
        if "dk" not in self._memo:
            self._memo["dk"] = BodyDirect(r).solve(st.lambda0 * l, start=(t, a), newton=False)
        dk = self._memo["dk"]
        if not dk.solved:
            return None
        h = np.array([c.h for c in dk.cables])
        return h, np.array([c.V for c in dk.cables]), st.lambda0 * l, dk.angles if free else a

    def _best(self, t, a, lam_max, obj, fx, free, bound, seed=None):
        """The best verified answer over the starts (None if no start gives one); a converged
        answer from ``seed`` (a neighbour's h, V, L0, angles) is taken at once. Multistart
        answers are remembered for the last target (a verdict and a sweep ask for the same
        min-max solve), so the same question always gets the same answer."""
        key = (t.tobytes(), np.asarray(a, float).tobytes(), lam_max, obj, fx, free, bound)
        self._at(key[:2])
        if key in self._memo:
            return self._memo[key]
        if seed is None and math.isfinite(lam_max) and self._memo.get((*key[:2], math.inf, *key[3:]), 0) is None:
            # the same starts found no verified point of this objective without the sag bound (a
            # relaxation of this problem): they are not tried again with it (sweeps ask for both)
            return None
        cand = None
        if seed is not None:
            cand = self._seeded(t, a, lam_max, obj, fx, free, bound, seed)
            if cand is not None and cand["status"] is SolverStatus.CONVERGED:
                return cand
        best = self._multistart(t, a, lam_max, obj, fx, free, bound)
        self._memo[key] = best
        if cand is not None and (best is None or cand["f"] < best["f"]):
            return cand  # verified, though IPOPT did not report convergence
        return best

    def _required(self, t, a, lam_max, fx, free, bound, seed):
        """The verified min-max Lambda optimum without the sag bound (None: none found), by continuation
        in the bound: first with the bound lifted to LIFTS times Lambda_max, where the NLP's box keeps
        IPOPT near the straight cables (without it, its steps wander to long, sagging branches: a worse
        local optimum or none, measured in ``benchmarks/audit_verdicts.py``); an optimum below the
        lifted bound is one of the problem without it. Then without the bound. A warm solve (paths,
        sweeps: ``seed``) goes from its seed, near its neighbour's answer, without the lifts."""
        for k in (LIFTS if math.isfinite(lam_max) and seed is None else ()):  # (a warm solve: from its seed)
            if not free and capped_cone_proof(self.robot, t, a, self.data.tmax, self.data.tmin, k * lam_max):
                continue  # certified: nothing within that bound either (a few ms, not a failing multistart)
            got = self._best(t, a, k * lam_max, "max", fx, free, bound, seed)
            if got is not None and float(np.max(got["lam"])) < k * lam_max * (1 - 1e-9):
                return got
        return self._best(t, a, math.inf, "max", fx, free, bound, seed)

    def _across(self, t, a, lam_max, obj, fx, free, bound, incumbent=None):
        """(candidate, optimal) within the sag bound found through the other objectives, or None:
        the feasible set does not depend on the objective, so neither may the verdict. Each other
        objective's multistart (its NLP converges from other starts: ``benchmarks/audit_pose.py``)
        gives points; an objective whose own starts all fail is solved from those points too; every
        point seeds this objective's solve, and the best answer is kept (a local optimum, as the
        multistart's); without one, another objective's point is reported reached, not optimal.
        ``incumbent``: this objective's own answer, kept unless a seeded one is better (a one-off
        solve: the multistart's starts enlarged by the other objectives' answers)."""
        others = [o for o in OBJECTIVES if o != obj]
        own = {o: self._best(t, a, lam_max, o, fx, free, bound) for o in others}
        pool = [c for c in (incumbent, *own.values()) if c is not None]
        for o in (o for o in others if own[o] is None):
            for c in list(pool):
                got = self._seeded(t, a, lam_max, o, fx, free, bound, (c["h"], c["V"], c["L0"], c["angles"]))
                if got is not None and self.answers.within(got, lam_max):
                    pool.append(got)
                    break
        best = incumbent
        for c in pool:
            if c is incumbent:
                continue
            mine = self._seeded(t, a, lam_max, obj, fx, free, bound, (c["h"], c["V"], c["L0"], c["angles"]))
            if mine is not None and self.answers.within(mine, lam_max) and (best is None or mine["f"] < best["f"]):
                best = mine
                best["method"] = "multistart via the other objectives' answers"
        if best is not None:
            return best, True
        if pool:
            pool[0]["method"] = "multistart (another objective)"
            return pool[0], False
        return None

    def _at(self, pose_key) -> None:
        """Forget the remembered answers (and the DK start) of another pose."""
        if self._memo.get("target") != pose_key:
            self._memo = {"target": pose_key}
            self.answers.misses = {}

    def excluded(self, target, angles=None, lambda_max: float | None = None, screen: bool = False) -> str | None:
        """The sag-bounded certificate (``capped_cone_proof``): a reason no lengths within
        ``lambda_max`` and the tension bounds hold the platform at this pose, or None (fixed
        orientation only: None for a free one). ``screen``: None at once where straight cables
        with tensions between the floors and the caps balance the platform (the certificate is
        then not expected to hold; a sweep's cheap filter)."""
        r, lam_max = self.robot, self.settings.lambda_max if lambda_max is None else float(lambda_max)
        if r.rigid and r.orientation_from_equilibrium:
            return None
        t, a = self._target(target, angles, False)
        if math.isinf(lam_max) or cone_of_chords(r, t) is not None:
            return None
        if screen:
            A = structure_matrix(r, t, a)
            b = np.zeros(A.shape[0])
            b[r.dim - 1] = r.weight
            tens = straight_tensions(r, t, a, float(np.max(self.data.tmin)))
            if np.linalg.norm(A @ tens - b) <= 1e-9 * r.weight and np.all(tens <= self.data.tmax):
                return None
        return capped_cone_proof(r, t, a, self.data.tmax, self.data.tmin, lam_max)

    def required_from_dk(self, target, angles=None) -> float:
        """Lambda* as the min-max Lambda optimum without sag bound from the DK start alone (nan when
        it gives no verified one): a quick estimate for points that ``excluded`` rules out, where
        the straight-cable starts end in local infeasibility and the DK start is the one that
        converges (CoGiRo's edges, measured). Local, like every spatial Lambda*."""
        t, a = self._target(target, angles, False)
        self._at((t.tobytes(), np.asarray(a, float).tobytes()))
        fx = check_fixed(self.settings.fixed, self.robot)
        prob = self.data.data(t, a, math.inf, "max", fx, False, None)
        nlp = build(self.robot, "max", False, prob["hrank"])
        dk = self._dk_start(t, a, False)
        cand = None if dk is None else self._run(nlp, prob, dk, t, a, "max")
        return float(np.max(cand["lam"])) if cand is not None else math.nan

    def _seeded(self, t, a, lam_max, obj, fx, free, bound, seed):
        """One solve from a neighbour's answer, primal-dual when its multipliers fit."""
        prob = self.data.data(t, a, lam_max, obj, fx, free, bound)
        nlp = build(self.robot, obj, free, prob["hrank"])
        duals = seed[4] if len(seed) > 4 else None
        cand = None
        if duals is not None and duals[0] == (obj, prob["lbg"].size, prob["lbx"].size):
            cand = self._newton(nlp, prob, seed[:4], t, a, obj, duals)
            if cand is None:
                cand = self._run(nlp, prob, seed[:4], t, a, obj, duals[1:3])
        if cand is None or cand["status"] is not SolverStatus.CONVERGED:
            cand = self._run(nlp, prob, seed[:4], t, a, obj)
        if cand is not None:
            cand["starts"] = 1
        return cand

    def _multistart(self, t, a, lam_max, obj, fx, free, bound):
        prob = self.data.data(t, a, lam_max, obj, fx, free, bound)
        nlp = build(self.robot, obj, free, prob["hrank"])
        best, count, extra = None, 0, []
        starts = self._starts(t, a, free, lam_max)
        if obj == "max":
            s = self._best(t, a, lam_max, "sum", fx, free, bound)
            if s is not None:
                extra = [(s["h"], s["V"], s["L0"], s["angles"])]
        for k, start in enumerate(itertools.chain(extra, starts)):
            count += 1
            cand = self._cold(nlp, prob, start, t, a, obj, tie=bool(extra) and k == 0)
            if cand is None:
                cand = self._run(nlp, prob, start, t, a, obj)
            if cand is None:
                continue
            status = cand["status"]
            if best is None or cand["f"] < best["f"] - 1e-12 * max(1.0, abs(best["f"])):
                best = cand
            if status is SolverStatus.CONVERGED and count >= 2:
                break
        if best is not None:
            best["starts"] = count
        return best

    def _run(self, nlp, prob, start, t, a, obj, duals=None):
        """One IPOPT solve from start (h, V, L0, angles), primal-dual when a neighbour's multipliers
        (lam_g, lam_x) are given; the verified candidate or None."""
        x0 = self.data.x0(prob, *start)
        kw = dict(x0=x0, p=prob["p"], lbx=prob["lbx"], ubx=prob["ubx"], lbg=prob["lbg"], ubg=prob["ubg"])
        solver = nlp.solver
        if duals is not None:
            solver = nlp.solver_warm
            kw.update(lam_g0=duals[0], lam_x0=duals[1])
        sol = solver(**kw)
        check_interrupted()
        stats = solver.stats()
        x = np.array(sol["x"]).ravel()
        status = from_ipopt(stats.get("return_status", ""))
        cand = self.answers.candidate(prob, x, t, a, obj, status)
        if cand is not None:
            cand["iterations"] = int(stats.get("iter_count", 0))
            lam_g, lam_x = np.array(sol["lam_g"]).ravel(), np.array(sol["lam_x"]).ravel()
            active = None
            if status is SolverStatus.CONVERGED:  # the active set, for the Newton fast path from here
                g = self._kkt(nlp)(x, prob["p"], lam_g)[1]
                active = newton.identify(x, g, prob["lbx"], prob["ubx"], prob["lbg"], prob["ubg"],
                                         lam_x=lam_x, lam_g=lam_g)
            cand["duals"] = ((obj, prob["lbg"].size, prob["lbx"].size), lam_g, lam_x, active)
        return cand
