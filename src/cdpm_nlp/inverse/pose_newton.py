"""The Newton fast path of the body IK (``inverse.pose``): from a neighbour's answer (its active set)
and, cold, from a guessed active set; a result counts only when certified (``compiled.newton``) and
verified (``inverse.pose_answer``). A mixin of ``BodyInverse``: it uses its ``robot``, ``data``,
``answers``, ``compiled`` and the evaluator cache ``_kkts``."""
from __future__ import annotations

import numpy as np

from cdpm_nlp.compiled import newton
from cdpm_nlp.compiled.fastcall import Packed
from cdpm_nlp.compiled.status import SolverStatus


class NewtonPath:
    """The Newton solves of ``BodyInverse`` (see the module docstring)."""

    def _kkt(self, nlp) -> newton.KKT:
        """The Newton method's KKT function of one NLP (see ``compiled``)."""
        return self._fn(nlp, "kkt", lambda: newton.KKT(*nlp.kkt, compile=self.compiled, quick=True))

    def _sens(self, nlp) -> Packed:
        """The NLP's parametric sensitivity (``inverse.pose_rates``)."""
        return self._fn(nlp, "sens", lambda: Packed(*nlp.sens, compile=self.compiled, quick=True))

    def _fn(self, nlp, kind: str, make):
        """One evaluator per NLP and kind, made on first use (the NLP is kept, so its id stays its own)."""
        key = (id(nlp), kind)
        if key not in self._kkts:
            self._kkts[key] = (nlp, make())
        return self._kkts[key][1]

    def _newton(self, nlp, prob, start, t, a, obj, duals):
        """The fast path from a neighbour's solution: Newton's method on the KKT system of its
        active set (corrected where the certification points elsewhere), accepted only as a
        certified strict local minimum (``compiled.newton.solve``) that passes the independent check."""
        if len(duals) < 4 or duals[3] is None:
            return None
        x0 = self.data.x0(prob, *start)
        r = newton.solve_active_set(self._kkt(nlp), prob["p"], x0, duals[1], prob["lbx"], prob["ubx"],
                                    prob["lbg"], prob["ubg"], duals[3])
        return self._certified(prob, r, t, a, obj)

    def _certified(self, prob, r: newton.NewtonResult, t, a, obj):
        """The verified candidate of a certified Newton result (None when it is not)."""
        if not r.ok:
            return None
        cand = self.answers.candidate(prob, r.x, t, a, obj, SolverStatus.CONVERGED)
        if cand is not None:
            cand["iterations"] = r.iterations
            cand["method"] = "newton"
            # the fifth entry: what the rates need at this point (``inverse.pose_rates``), kept from Newton
            cand["duals"] = ((obj, prob["lbg"].size, prob["lbx"].size), r.lam_g, r.lam_x, r.active,
                             (r.kkt, r.x, prob["p"], prob["Lr"], prob["hrank"]))
        return cand

    def _cold(self, nlp, prob, start, t, a, obj, tie: bool = False):
        """Newton from a cold start with a guessed active set, accepted only when certified (as
        ``_newton``): for 'sum' and 'tension' no inequality active (their usual optimum); for 'max'
        from the 'sum' answer (``tie``), the epigraph rows of its redundancy + 1 largest aspect
        ratios (a min-max optimum ties that many); otherwise None (IPOPT decides)."""
        if obj == "max" and not tie:
            return None
        lbx, ubx, lbg, ubg = prob["lbx"], prob["ubx"], prob["lbg"], prob["ubg"]
        x0 = self.data.x0(prob, *start)
        if np.any(x0 <= lbx) or np.any(x0 >= ubx):
            return None
        eq = (lbg == ubg) & np.isfinite(lbg)
        g_hi = eq.copy()
        if obj == "max":
            n = self.robot.n
            lam = np.asarray(start[2]) / prob["l"]
            k = min(max(self.robot.redundancy, 0) + 1, n)
            g_hi[lbg.size - n + np.argsort(lam)[-k:]] = True
        off = np.zeros(lbx.size, bool)
        act = newton.ActiveSet(off, off.copy(), eq.copy(), g_hi)
        # the multipliers that best fit the start's gradient on the guessed rows (least squares): with
        # none, a linear objective's KKT matrix has no curvature and is singular
        kkt = self._kkt(nlp)
        grad, _, J, _ = kkt(x0, prob["p"], np.zeros(lbg.size))
        lam0 = np.zeros(lbg.size)
        lam0[g_hi] = np.linalg.lstsq(J[g_hi].T, -grad, rcond=None)[0]
        return self._certified(prob, newton.solve_active_set(kkt, prob["p"], x0, lam0, lbx, ubx, lbg, ubg, act),
                               t, a, obj)
