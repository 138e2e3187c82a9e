"""Sag-bounded inverse kinematics as a constrained NLP (CasADi + IPOPT).

Unknowns per cable: H_i, V_i [N] and the unstretched length L0_i [m] (the paper's eta_i).

    minimise   sum_i Lambda_i         ('sum')   or   max_i Lambda_i ('max', epigraph variable t)
    subject to anchor_i + end_point_i(H_i, V_i, L0_i) = target      (2n: Eq. 5 plus targeting, Eq. 6)
               sum H_i = 0,  sum (V_i - w_i L0_i) = M g             (2: Eq. 4)
               Lambda_i = L0_i / l_i <= Lambda_max                   (sag bound)
               T_anchor,i <= max_tension_i,  T_end,i >= min_tension_i (default 1e-3 M g)
               sign(H_i) = sign(x_T - x_anchor,i)                     (the catenary's span has H's sign)

It is built once per cable count and objective in dimensionless variables (lengths over the largest
chord, forces over the weight carried), with target, cable data and scales as parameters, and is
reused for every target. An active-set Newton method on its KKT conditions (``newton``) is tried
first, IPOPT after it. A result is 'reached' only when IPOPT converged (not "acceptable level") or
Newton certified a strict local minimum, and an independent NumPy re-evaluation puts every cable end
within 1e-9 m of the target with the forces balanced within 1e-9 of the weight.
"""
from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field, replace
from functools import lru_cache

import casadi as ca
import numpy as np

from . import cable, newton
from .fastcall import Packed, pack
from .direct import CableState, DirectSolver, chords
from .errors import UsageError
from .robot import OBJECTIVES, InverseSettings, Robot
from .status import IKStatus, SolverStatus, check_interrupted, from_ipopt
from .verify import Verification, verify

POSITION_TOL = 1e-9  # m
FORCE_TOL = 1e-9  # relative to the weight carried
BOUND_TOL = 1e-9  # relative slack allowed on Lambda_max and tension bounds in verification
RESTART_LAMBDA0 = (1.0, 1.05, 1.2, 1.5, 2.0)
CONTINUATION_DEPTH = 2  # a failed warm Newton solve retries via the midpoint, up to quarter jumps


def _ipopt_options(max_iter: int = 300) -> dict:
    return {
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
        "ipopt.tol": 1e-12,
        "ipopt.constr_viol_tol": 1e-12,
        "ipopt.max_iter": max_iter,
        "ipopt.mu_strategy": "monotone",
        "error_on_fail": False,
    }


def _ipopt_warm_options() -> dict:
    """IPOPT from a neighbour's primal-dual solution: small barrier, little push off the bounds.
    Capped at 60 iterations: where it succeeds it takes 20-35, no fewer than a cold solve, and from
    a poor neighbour it could wander for hundreds (the cold solve follows then)."""
    o = _ipopt_options(max_iter=60)
    o.update({"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-6,
              "ipopt.warm_start_bound_push": 1e-9, "ipopt.warm_start_bound_frac": 1e-9,
              "ipopt.warm_start_slack_bound_push": 1e-9, "ipopt.warm_start_slack_bound_frac": 1e-9,
              "ipopt.warm_start_mult_bound_push": 1e-9})
    return o


@dataclass(frozen=True)
class _Nlp:
    solver: ca.Function
    solver_warm: ca.Function  # the same NLP, for primal-dual warm starts
    g_jac: tuple  # packed (x, p) -> (g, jac g), for the final polish
    kkt: tuple  # newton.kkt_function: one Newton iteration's KKT matrix, right-hand side and residual
    n: int
    objective: str


def build_nlp(n: int, objective: str) -> _Nlp:
    """The IK NLP for n cables (dimensionless), built once per thread and reused for every robot
    and target (CasADi solver objects must not be shared between threads)."""
    return _build_nlp(n, objective, threading.get_ident())


@lru_cache(maxsize=None)
def _build_nlp(n: int, objective: str, _thread: int) -> _Nlp:
    if objective not in OBJECTIVES:
        raise UsageError(f"objective: must be one of {', '.join(OBJECTIVES)}, got {objective!r}")
    h, v, ell = ca.SX.sym("h", n), ca.SX.sym("v", n), ca.SX.sym("L0", n)
    anc, tgt = ca.SX.sym("anchor", n, 2), ca.SX.sym("target", 2)
    om, ka, inv_l = ca.SX.sym("w", n), ca.SX.sym("EA", n), ca.SX.sym("inv_chord", n)
    W = ca.SX.sym("W")
    vdir = ca.SX.sym("vertical", n)  # -1: hanging straight down to the target, +1: standing, 0: neither
    # tension rows are T^2 / bound^2 (bounds then 1), so that IPOPT's absolute tolerances are
    # relative to each bound however small it is
    s_ta, s_te = ca.SX.sym("inv_tmax2", n), ca.SX.sym("inv_tmin2", n)
    p = ca.vertcat(ca.vec(anc), tgt, om, ka, inv_l, W, vdir, s_ta, s_te)
    ends, ta2, te2 = [], [], []
    for i in range(n):
        x, y = cable.end_point(h[i], v[i], ell[i], om[i], ka[i])
        # A vertical cable (target on its anchor's vertical) has H = 0 and, on the branch kept by
        # the sign of its end force, y = L0 (w L0/2 - V)/EA -/+ L0 (Eq. 3 at H = 0). Stating it so
        # keeps the problem smooth where the cable goes unloaded (end tension 0, a kink of Eq. 3).
        y_vert = ell[i] * (om[i] * ell[i] / 2 - v[i]) / ka[i] + vdir[i] * ell[i]
        is_vert = vdir[i] * vdir[i] > 0.5
        ends += [ca.if_else(is_vert, h[i], anc[i, 0] + x - tgt[0]),
                 ca.if_else(is_vert, anc[i, 1] + y_vert - tgt[1], anc[i, 1] + y - tgt[1])]
        ta2.append((h[i] ** 2 + v[i] ** 2) * s_ta[i])
        te2.append((h[i] ** 2 + (om[i] * ell[i] - v[i]) ** 2) * s_te[i])
    eq = ca.vertcat(*ends, ca.sum1(h), ca.sum1(v) - ca.dot(om, ell) - W)
    lam = ell * inv_l
    xs = [h, v, ell]
    g = [eq, ca.vertcat(*ta2), ca.vertcat(*te2), v - om * ell]
    if objective == "sum":
        f = ca.sum1(lam)
    else:
        t = ca.SX.sym("t")
        xs.append(t)
        g.append(lam - t)
        f = t
    X = ca.vertcat(*xs)
    problem = {"x": X, "p": p, "f": f, "g": ca.vertcat(*g)}
    solver = ca.nlpsol(f"ik_{objective}_{n}", "ipopt", problem, _ipopt_options())
    solver_warm = ca.nlpsol(f"ik_{objective}_{n}_warm", "ipopt", problem, _ipopt_warm_options())
    G = ca.vertcat(*g)
    g_jac = pack(f"ik_g_{n}_{objective}", [X, p], [G, ca.jacobian(G, X)])
    kkt = newton.kkt_function(f"ik_kkt_{objective}_{n}", X, p, f, G)
    return _Nlp(solver, solver_warm, g_jac, kkt, n, objective)


@dataclass(frozen=True)
class WarmStart:
    """A converged neighbour: its (H, V, L0) [N, N, m], and for the Newton fast path its scaled
    multipliers and active set, valid for the same objective, prescribed cables and sag bound."""

    raw: tuple[np.ndarray, np.ndarray, np.ndarray]
    objective: str
    fixed: tuple[tuple[int, float], ...]
    lambda_max: float
    lam_g: np.ndarray
    lam_x: np.ndarray
    active: newton.ActiveSet
    target: tuple[float, float] = (math.nan, math.nan)
    previous: tuple | None = None  # (target, raw, lam_g) of the solution before it in a chain

    def fits(self, objective: str, fixed, lambda_max: float) -> bool:
        """Its multipliers and active set belong to this problem (same objective, prescribed
        cables and sag bound)."""
        return self.objective == objective and self.fixed == fixed and self.lambda_max == lambda_max

    def predicted(self, target) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
        """(H, V, L0) and multipliers extrapolated along a straight chain of targets (a secant
        predictor), or this solution itself when the chain is not straight."""
        if self.previous is None:
            return self.raw, self.lam_g
        t0, raw0, lam0 = self.previous
        d1 = np.subtract(self.target, t0)
        d2 = np.subtract(target, self.target)
        n1, n2 = float(np.hypot(*d1)), float(np.hypot(*d2))
        if n1 == 0 or n2 == 0 or n2 > 2 * n1 or float(d1 @ d2) < 0.999 * n1 * n2:
            return self.raw, self.lam_g
        s = n2 / n1
        raw = tuple(a + s * (a - b) for a, b in zip(self.raw, raw0))
        return raw, self.lam_g + s * (self.lam_g - lam0)


@dataclass
class _Sol:
    status: SolverStatus
    raw: tuple[np.ndarray, np.ndarray, np.ndarray]
    prob: dict
    iterations: int
    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    method: str
    active: newton.ActiveSet | None = None  # known when a Newton method certified it


@dataclass(frozen=True)
class InverseResult:
    """Outcome of one inverse solve.

    status: reached / unreachable / failed (after verification). cables and position are given only
    when reached. required_lambda: the smallest Lambda_max that reaches the target (None when no
    Lambda_max does, or when it was not computed). active: bounds the optimum sits on.
    """

    status: IKStatus
    target: tuple[float, float]
    lambda_max: float
    objective: str
    cables: tuple[CableState, ...] = ()
    position: np.ndarray | None = None
    required_lambda: float | None = None
    verification: Verification | None = None
    stable: bool = False
    stiffness_eigenvalues: np.ndarray | None = None
    active: tuple[str, ...] = ()
    reason: str = ""
    solver_status: SolverStatus | None = None
    iterations: int = 0
    solve_time: float = 0.0
    fixed: tuple[tuple[int, float], ...] = ()
    raw: tuple[np.ndarray, np.ndarray, np.ndarray] | None = field(default=None, repr=False)
    robot: Robot | None = field(default=None, repr=False)
    method: str = ""
    warm: WarmStart | None = field(default=None, repr=False)

    @property
    def reached(self) -> bool:
        return self.status is IKStatus.REACHED

    @property
    def aspect_ratios(self) -> np.ndarray:
        return np.array([c.aspect_ratio for c in self.cables])

    def to_dict(self) -> dict:
        def num(x):
            return None if x is None or not math.isfinite(x) else float(x)

        return {
            "status": self.status.value,
            "target": list(self.target),
            "lambda_max": num(self.lambda_max),
            "objective": self.objective,
            "fixed": {str(i + 1): lam for i, lam in self.fixed},
            "required_lambda": num(self.required_lambda),
            "position": None if self.position is None else [float(v) for v in self.position],
            "stable": self.stable,
            "stiffness_eigenvalues": None if self.stiffness_eigenvalues is None
            else [float(v) for v in self.stiffness_eigenvalues],
            "robot": self.robot.to_dict() if self.robot is not None else None,
            "cables": [c.to_dict() for c in self.cables],
            "verification": None if self.verification is None else self.verification.to_dict(),
            "active_bounds": list(self.active),
            "reason": self.reason,
            "solver_status": None if self.solver_status is None else self.solver_status.value,
            "method": self.method,
            "iterations": self.iterations,
            "solve_time": self.solve_time,
        }


def _in_hull_interior(points: np.ndarray, q: np.ndarray, tol: float) -> bool:
    """Is q strictly inside the convex hull of the points (where internal forces are unbounded)?"""
    d = points - q
    ang = np.sort(np.arctan2(d[:, 1], d[:, 0]))
    gaps = np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi]))
    return bool(np.all(np.hypot(*d.T) > tol) and np.max(gaps) < np.pi - 1e-12)


def reachability_precheck(robot: Robot, target) -> str | None:
    """Exact reasons why no Lambda_max reaches the target, or None when none applies.

    - A cable's span has the sign of its H (x(L0) = H * positive), so the horizontal forces on the
      end-effector can only balance with anchors strictly on both sides of the target, or with every
      anchor on its vertical. A target on the vertical through the leftmost or rightmost anchor (the
      paper's cases (a)) is therefore never reached: H -> 0 needs L0 -> infinity.
    - A catenary is convex, so a cable from an anchor at or below the target pulls it down: some
      anchor must lie strictly above the target to carry the weight. More generally a cable pulls
      along its chord or below it, so the upward vertical must lie in the cone of the chords.
    """
    a = robot.anchors
    t = np.asarray(target, dtype=float)
    d = a - t
    dist = np.hypot(d[:, 0], d[:, 1])
    tol = 1e-12 * max(robot.span, float(dist.max()))
    if dist.min() <= tol:
        return "the target coincides with an anchor"
    left, right = bool((d[:, 0] < -tol).any()), bool((d[:, 0] > tol).any())
    if (left or right) and not (left and right):
        side = "left of" if left else "right of"
        return (f"every anchor off the target's vertical lies {side} it: the horizontal cable forces "
                "cannot balance for any cable length")
    if not (d[:, 1] > tol).any():
        return "no anchor lies above the target: sagging cables cannot carry the weight"
    # A catenary is convex, so the force of a cable on its end lies between its chord and the
    # downward vertical: the weight is carried only if the upward vertical e_y lies in the cone of
    # the chord directions c_i. By Farkas' lemma it does not when some direction n has n.e_y > 0 and
    # n.c_i <= 0 for every i; in the plane such an n, if any, is e_y or normal to a chord.
    c = d / dist[:, None]
    normals = np.concatenate([c[:, ::-1] * [1.0, -1.0], c[:, ::-1] * [-1.0, 1.0], [[0.0, 1.0]]])
    if ((normals[:, 1] > 1e-9) & (normals @ c.T <= 1e-15).all(axis=1)).any():
        return ("the upward vertical lies outside the cone of the cable chords: a sagging cable pulls "
                "along its chord or below it, so no cable tensions carry the weight")
    return None


class InverseSolver:
    """Sag-bounded IK for one robot. NLPs are built once (per cable count) and reused."""

    def __init__(self, robot: Robot, settings: InverseSettings | None = None) -> None:
        self.robot = robot
        self.settings = settings or InverseSettings()
        self.direct = DirectSolver(robot)
        self._nlp = {obj: build_nlp(robot.n, obj) for obj in OBJECTIVES}
        self._kkt = {obj: newton.KKT(*nlp.kkt) for obj, nlp in self._nlp.items()}
        self._gjac = {obj: Packed(*nlp.g_jac) for obj, nlp in self._nlp.items()}
        self._last_start = None
        # per-robot constants of _problem
        cab = robot.cables
        self._tmax_given = np.array([np.inf if c.max_tension is None else c.max_tension for c in cab])
        self._no_max = np.array([c.max_tension is None for c in cab])
        self._tmin = np.array([self.settings.min_tension_ratio * robot.weight if c.min_tension is None
                               else c.min_tension for c in cab])

    # ------------------------------------------------------------------ problem data per target
    def _problem(self, target: np.ndarray, lambda_max: float, objective: str,
                 fixed: tuple[tuple[int, float], ...], trust_cap: float | None = None) -> dict:
        r, n = self.robot, self.robot.n
        a, w, EA = r.anchors, r.weight_per_length, r.EA
        d = target - a
        dx = d[:, 0]
        l = np.hypot(dx, d[:, 1])
        Lr = float(l.max())
        Fr = r.weight + float(np.sum(w * l))
        lbar = l / Lr
        # within a tenth of the position tolerance of the anchor's vertical, H = 0 is exact enough
        vertical = np.abs(dx) <= 0.1 * min(POSITION_TOL, 1e-11 * Lr) + 1e-12 * Lr
        above = d[:, 1] < 0  # the anchor is above the target
        tmax = self._tmax_given
        auto = _in_hull_interior(a, target, 1e-12 * Lr)
        if auto:
            tmax = np.where(self._no_max, self.settings.max_strain * EA, tmax)
        if trust_cap is not None:  # an artificial cap (a multiple of the weight carried), see _bounded
            tmax = np.minimum(tmax, trust_cap * Fr)
        tmin = self._tmin
        capped, floored = np.isfinite(tmax), tmin > 0
        # p = [anchors (column-major), target, w, EA, 1/lbar, W, vdir, (Fr/tmax)^2, (Fr/tmin)^2]
        p = np.empty(8 * n + 3)
        p[:2 * n] = a.T.ravel() / Lr
        p[2 * n:2 * n + 2] = target / Lr
        p[2 * n + 2:3 * n + 2] = w * Lr / Fr
        p[3 * n + 2:4 * n + 2] = EA / Fr
        p[4 * n + 2:5 * n + 2] = 1 / lbar
        p[5 * n + 2] = r.weight / Fr
        p[5 * n + 3:6 * n + 3] = np.where(vertical, np.where(above, -1.0, 1.0), 0.0)
        p[6 * n + 3:7 * n + 3] = np.where(capped, (Fr / np.where(capped, tmax, 1.0)) ** 2, 1.0)
        p[7 * n + 3:8 * n + 3] = np.where(floored, (Fr / np.where(floored, tmin, 1.0)) ** 2, 1.0)
        # bounds on x = [h, v, L0, (t)]
        # A vertical cable's H is left free: its x equation pins H = 0, and the sign of its end
        # force (below) keeps it on the smooth branch (no tension zero inside the span).
        m = objective == "max"
        lbx, ubx = np.full(3 * n + m, -np.inf), np.full(3 * n + m, np.inf)
        lbx[:n][~vertical & (dx >= 0)] = 0.0
        ubx[:n][~vertical & (dx <= 0)] = 0.0
        ubx[n:2 * n][vertical & ~above] = 0.0  # standing: V <= 0
        ell_lo = np.maximum(lbar / (1 + tmax / EA), 1e-9 * lbar)
        lbx[2 * n:3 * n] = ell_lo
        if not math.isinf(lambda_max):
            ubx[2 * n:3 * n] = lambda_max * lbar
        for i, lam in fixed:
            lbx[2 * n + i] = ubx[2 * n + i] = lam * lbar[i]
        ng = 5 * n + 2 + m * n
        lbg, ubg = np.full(ng, -np.inf), np.full(ng, np.inf)
        lbg[:2 * n + 2] = ubg[:2 * n + 2] = 0.0
        ubg[2 * n + 2:3 * n + 2][capped] = 1.0
        lbg[3 * n + 2:4 * n + 2][floored] = 1.0
        lbg[4 * n + 2:5 * n + 2][vertical & above] = 0.0  # hanging: V - w L0 >= 0
        if m:
            ubg[5 * n + 2:] = 0.0
        return dict(l=l, Lr=Lr, Fr=Fr, lbar=lbar, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg,
                    tmax=tmax, tmin=tmin, auto_cap=auto, lambda_max=lambda_max)

    def _x0(self, prob: dict, objective: str, H, V, L0) -> np.ndarray:
        x = np.concatenate([H / prob["Fr"], V / prob["Fr"], L0 / prob["Lr"]])
        x = np.clip(x, prob["lbx"][: x.size], prob["ubx"][: x.size])
        if objective == "max":
            x = np.append(x, np.max(L0 / prob["l"]))
        return x

    def warm_start(self, target, lambda0: float | None = None):
        """DK solution (H, V, L0) at lambda0 times the chords to the target: the paper's start.
        The last one is kept: a hard target asks for the same start several times."""
        lam0 = self.settings.lambda0 if lambda0 is None else lambda0
        key = (float(target[0]), float(target[1]), float(lam0))
        if self._last_start is not None and self._last_start[0] == key:
            return self._last_start[1]
        self._last_start = (key, self._dk_start(target, lam0))
        return self._last_start[1]

    def _dk_start(self, target, lam0: float):
        L0 = lam0 * chords(self.robot, target)
        res = self.direct.solve(L0, trial=target)
        H, V, L0 = res.arrays()
        if not np.all(np.isfinite(np.concatenate([H, V]))):
            H, V = self.direct.initial_guess(L0, target)
        return H, V, L0

    # ------------------------------------------------------------------ one NLP solve
    def _solve_nlp(self, target, objective, lambda_max, fixed, start, trust_cap=None) -> _Sol:
        """One solve: the active-set Newton fast path when ``start`` is a compatible WarmStart,
        else (or when it is not accepted) IPOPT."""
        nlp = self._nlp[objective]
        prob = self._problem(target, lambda_max, objective, fixed, trust_cap)
        raw0 = start.raw if isinstance(start, WarmStart) else start
        x0 = self._x0(prob, objective, *raw0)
        if np.any(prob["lbx"] > prob["ubx"]):  # e.g. lambda_max below the shortest length a cap allows
            return self._finish(SolverStatus.INFEASIBLE, prob, x0, np.zeros(prob["lbg"].size),
                                np.zeros(x0.size), 0, "bounds")
        if isinstance(start, WarmStart) and start.fits(objective, fixed, lambda_max):
            r = self._warm_newton(target, objective, lambda_max, fixed, start, trust_cap, prob,
                                  CONTINUATION_DEPTH)
            if r.ok:
                return self._finish(SolverStatus.CONVERGED, prob, r.x, r.lam_g, r.lam_x, r.iterations, "newton",
                                    r.active)
        else:
            # cold start: Newton from a guessed active set, corrected by the certification's
            # findings; accepted only when certified (first and second order), else IPOPT
            r = self._cold_newton(objective, prob, x0, raw0)
            if r is not None and r.ok:
                return self._finish(SolverStatus.CONVERGED, prob, r.x, r.lam_g, r.lam_x, r.iterations, "newton",
                                    r.active)
        args = dict(p=prob["p"], lbx=prob["lbx"], ubx=prob["ubx"], lbg=prob["lbg"], ubg=prob["ubg"])
        if isinstance(start, WarmStart) and start.objective == objective and start.lam_x.size == x0.size:
            try:
                sol = nlp.solver_warm(x0=x0, lam_g0=start.lam_g, lam_x0=start.lam_x, **args)
                ok = from_ipopt(nlp.solver_warm.stats().get("return_status", "")) is SolverStatus.CONVERGED
            except RuntimeError:
                ok = False
            check_interrupted()
            if ok:
                x = self._polish(nlp, prob, np.asarray(sol["x"]).ravel())
                return self._finish(SolverStatus.CONVERGED, prob, x, np.asarray(sol["lam_g"]).ravel(),
                                    np.asarray(sol["lam_x"]).ravel(),
                                    int(nlp.solver_warm.stats().get("iter_count", 0)), "ipopt")
        try:
            sol = nlp.solver(x0=x0, **args)
        except RuntimeError:  # CasADi refuses the problem (e.g. evaluation errors at the start)
            check_interrupted()
            return self._finish(SolverStatus.ERROR, prob, x0, np.zeros(prob["lbg"].size), np.zeros(x0.size), 0,
                                "ipopt")
        check_interrupted()
        stats = nlp.solver.stats()
        status = from_ipopt(stats.get("return_status", ""))
        iters = int(stats.get("iter_count", 0))
        x = np.asarray(sol["x"]).ravel()
        if status is SolverStatus.ACCEPTABLE and np.all(np.isfinite(x)):
            # "acceptable" is not success: restart once from there with the multipliers
            try:
                sol = nlp.solver(x0=x, lam_g0=sol["lam_g"], lam_x0=sol["lam_x"], **args)
            except RuntimeError:
                pass
            stats = nlp.solver.stats()
            iters += int(stats.get("iter_count", 0))
            status = from_ipopt(stats.get("return_status", ""))
            x = np.asarray(sol["x"]).ravel()
        lam_g = np.asarray(sol["lam_g"]).ravel()
        if status is SolverStatus.CONVERGED:
            x = self._polish(nlp, prob, x)
        elif status is not SolverStatus.INFEASIBLE and np.all(np.isfinite(x)) and np.all(np.isfinite(lam_g)):
            # IPOPT stopped short (acceptable level, tiny search direction, iteration limit): certify
            # the point ourselves with the active-set Newton method (first and second order) or not
            g = self._gjac[objective](x, prob["p"])[0]
            act = newton.identify(x, g, prob["lbx"], prob["ubx"], prob["lbg"], prob["ubg"], tol=1e-6,
                                  lam_x=np.asarray(sol["lam_x"]).ravel(), lam_g=lam_g)
            r = newton.solve(self._kkt[objective], prob["p"], x, lam_g, prob["lbx"], prob["ubx"], prob["lbg"],
                             prob["ubg"], act)
            if r.ok:
                return self._finish(SolverStatus.CONVERGED, prob, r.x, r.lam_g, r.lam_x, iters + r.iterations,
                                    "ipopt+newton", r.active)
        return self._finish(status, prob, x, lam_g, np.asarray(sol["lam_x"]).ravel(), iters, "ipopt")

    def _warm_newton(self, target, objective, lambda_max, fixed, start: WarmStart, trust_cap, prob,
                     depth: int) -> newton.NewtonResult:
        """The Newton fast path from a neighbour's solution; when it fails and ``depth`` > 0, by way
        of the midpoint of the jump (a continuation step: Newton converges from nearer neighbours)."""
        raw_p, lam_p = start.predicted(target)
        r = newton.solve_active_set(self._kkt[objective], prob["p"], self._x0(prob, objective, *raw_p), lam_p,
                                    prob["lbx"], prob["ubx"], prob["lbg"], prob["ubg"], start.active)
        if r.ok or depth <= 0 or not np.all(np.isfinite(start.target)):
            return r
        mid = 0.5 * (np.asarray(start.target) + target)
        if reachability_precheck(self.robot, mid) is not None:  # e.g. on an anchor: no detour there
            return r
        pm = self._problem(mid, lambda_max, objective, fixed, trust_cap)
        if np.any(pm["lbx"] > pm["ubx"]):
            return r
        rm = self._warm_newton(mid, objective, lambda_max, fixed, start, trust_cap, pm, depth - 1)
        if not rm.ok:
            return r
        sm = self._finish(SolverStatus.CONVERGED, pm, rm.x, rm.lam_g, rm.lam_x, rm.iterations, "newton", rm.active)
        ws = self._warm_of(sm, objective, fixed, lambda_max, mid)
        r2 = self._warm_newton(target, objective, lambda_max, fixed, ws, trust_cap, prob, depth - 1)
        r2.iterations += r.iterations + rm.iterations
        return r2 if r2.ok else r

    def _verified(self, target, objective, lambda_max, fixed, start, trust_cap=None):
        """One solve from ``start`` and its independent check: (sol, verification, active bounds, ok)."""
        sol = self._solve_nlp(target, objective, lambda_max, fixed, start, trust_cap)
        ver, ok, active = self._check(target, sol.raw, sol.prob)
        return sol, ver, active, sol.status is SolverStatus.CONVERGED and ok

    def _cold_newton(self, objective, prob, x0, raw0):
        """Newton from a cold start with a guessed active set: for 'sum' no inequality (its usual
        optimum); for 'max' the epigraph rows of n - 1 cables (the min-max optimum typically ties
        n - 1 aspect ratios): those of the start itself when its aspect ratios differ (a given
        solution), then those of the certified 'sum' optimum, else all but the most tensioned cable."""
        lbx, ubx, lbg = prob["lbx"], prob["ubx"], prob["lbg"]
        if np.any(x0 <= lbx) or np.any(x0 >= ubx):
            return None
        if objective == "sum":
            return self._newton_from(objective, prob, x0, np.zeros(lbg.size, bool))
        n = self.robot.n
        lbar = prob["lbar"]
        starts = []
        lam0 = x0[2 * n:3 * n] / lbar
        if np.ptp(lam0) > 1e-9 * np.max(lam0):
            starts.append((x0, int(np.argmin(lam0))))
        ps = self._problem_like(prob, "sum")
        rs = self._cold_newton("sum", ps, x0[:-1], raw0)
        if rs is not None and rs.ok and np.all(rs.x > lbx[:-1]) and np.all(rs.x < ubx[:-1]):
            lam_i = rs.x[2 * n:3 * n] / lbar
            starts.append((np.append(rs.x, np.max(lam_i)), int(np.argmin(lam_i))))
        if not starts:
            H, V, L0 = raw0
            starts.append((x0, int(np.argmax(np.hypot(H, self.robot.weight_per_length * L0 - V)))))
        r = None
        for xs, loose in starts:
            g_hi = np.zeros(lbg.size, bool)
            g_hi[-n:] = True
            g_hi[lbg.size - n + loose] = False
            r = self._newton_from(objective, prob, xs, g_hi)
            if r.ok:
                break
        return r

    def _newton_from(self, objective, prob, x0, g_hi):
        """Active-set Newton from x0 with the rows ``g_hi`` at their upper bounds and least-squares
        multipliers."""
        lbx, ubx, lbg, ubg = prob["lbx"], prob["ubx"], prob["lbg"], prob["ubg"]
        none = np.zeros(x0.size, bool)
        act = newton.ActiveSet(none, none.copy(), np.zeros(lbg.size, bool), g_hi)
        gf, _, J, _ = self._kkt[objective](x0, prob["p"], np.zeros(lbg.size))
        rows = (lbg == ubg) | g_hi
        lam = np.zeros(lbg.size)
        lam[rows] = -np.linalg.lstsq(J[rows].T, gf, rcond=None)[0]
        return newton.solve_active_set(self._kkt[objective], prob["p"], x0, lam, lbx, ubx, lbg, ubg, act)

    @staticmethod
    def _problem_like(prob: dict, objective: str) -> dict:
        """The same problem data for the other objective (the 'max' rows and variable dropped or added)."""
        n = prob["lbar"].size
        q = dict(prob)
        if objective == "sum" and prob["lbx"].size == 3 * n + 1:
            q.update(lbx=prob["lbx"][:-1], ubx=prob["ubx"][:-1], lbg=prob["lbg"][:-n], ubg=prob["ubg"][:-n])
        return q

    def _finish(self, status, prob, x, lam_g, lam_x, iters, method, active=None) -> _Sol:
        n = self.robot.n
        raw = (x[:n] * prob["Fr"], x[n:2 * n] * prob["Fr"], x[2 * n:3 * n] * prob["Lr"])
        return _Sol(status, raw, prob, iters, x, lam_g, lam_x, method, active)

    def _warm_of(self, sol: _Sol, objective, fixed, lambda_max, target, start=None) -> WarmStart:
        act = sol.active
        if act is None:
            g = self._gjac[objective](sol.x, sol.prob["p"])[0]
            pr = sol.prob
            act = newton.identify(sol.x, g, pr["lbx"], pr["ubx"], pr["lbg"], pr["ubg"], lam_x=sol.lam_x,
                                  lam_g=sol.lam_g)
        prev = None
        if isinstance(start, WarmStart) and start.fits(objective, fixed, lambda_max):
            prev = (start.target, start.raw, start.lam_g)
        return WarmStart(sol.raw, objective, fixed, lambda_max, sol.lam_g, sol.lam_x, act, tuple(target), prev)

    def _polish(self, nlp: _Nlp, prob: dict, x: np.ndarray) -> np.ndarray:
        """Minimum-norm Newton corrections onto the equality constraints and the active inequality
        constraints (held at their bounds), moving only variables that are off their bounds, so
        that prescribed lengths and active bounds hold exactly rather than to IPOPT's tolerance."""
        n = self.robot.n
        lo, hi = prob["lbx"], prob["ubx"]
        lbg, ubg = prob["lbg"], prob["ubg"]
        scale = np.maximum(1.0, np.abs(x))
        free = (x - lo > 1e-9 * scale) & (hi - x > 1e-9 * scale)
        free[3 * n:] = False  # the epigraph variable follows from the lengths
        gj = self._gjac[nlp.objective]
        g0 = gj(x, prob["p"])[0]
        tol = 1e-6 * np.maximum(1.0, np.abs(g0))
        at_lo = np.isfinite(lbg) & (np.abs(g0 - lbg) <= tol)
        at_hi = np.isfinite(ubg) & (np.abs(g0 - ubg) <= tol)
        rows = at_lo | at_hi
        if nlp.objective == "max":  # epigraph rows Lambda_i - t <= 0: t is set from the lengths below
            rows[-n:] = False
        target = np.where(at_lo, lbg, ubg)[rows]
        for _ in range(4):
            G, J = gj(x, prob["p"])
            c = G[rows] - target
            if np.max(np.abs(c), initial=0.0) < 1e-15:
                break
            A = J[rows][:, free]
            step = np.linalg.lstsq(A, -c, rcond=None)[0]
            xn = x.copy()
            xn[free] += step
            cn = gj(xn, prob["p"])[0][rows] - target
            if not np.all(np.isfinite(cn)) or np.max(np.abs(cn)) >= np.max(np.abs(c)):
                break
            x = xn
        if nlp.objective == "max":
            x[3 * n] = float(np.max(x[2 * n:3 * n] / prob["lbar"]))
        return x

    def _check(self, target, raw, prob) -> tuple[Verification, bool, tuple[str, ...]]:
        """Independent verification of a candidate, including its bounds; returns (ver, ok, active)."""
        r = self.robot
        H, V, L0 = raw
        ver, _ = verify(r, H, V, L0, position=target)
        ok = ver.ok(max(POSITION_TOL, 1e-11 * prob["Lr"]), FORCE_TOL)
        lam = L0 / prob["l"]
        ta = np.hypot(H, V)
        te = np.hypot(H, r.weight_per_length * L0 - V)
        lm = prob["lambda_max"]
        ok = ok and bool(np.all(lam <= lm * (1 + BOUND_TOL)))
        ok = ok and bool(np.all(ta <= prob["tmax"] * (1 + BOUND_TOL)))
        ok = ok and bool(np.all(te >= prob["tmin"] * (1 - BOUND_TOL)))
        active = []
        for i in range(r.n):
            if math.isfinite(lm) and lam[i] >= lm * (1 - 1e-7):
                active.append(f"cable {i + 1}: Lambda at lambda_max")
            if math.isfinite(prob["tmax"][i]) and ta[i] >= prob["tmax"][i] * (1 - 1e-7):
                kind = "default cap max_strain*EA" if prob["auto_cap"] and r.cables[i].max_tension is None else "max_tension"
                active.append(f"cable {i + 1}: anchor tension at {kind}")
            if prob["tmin"][i] > 0 and te[i] <= prob["tmin"][i] * (1 + 1e-7):
                kind = "default min_tension_ratio*M*g" if r.cables[i].min_tension is None else "min_tension"
                active.append(f"cable {i + 1}: end tension at {kind}")
        return ver, ok, tuple(active)

    # ------------------------------------------------------------------ public API
    def solve(self, target, *, lambda_max: float | None = None, objective: str | None = None,
              fixed=None, warm=None, required: bool = True) -> InverseResult:
        """Sag-bounded IK at ``target`` [m].

        lambda_max, objective, fixed default to the settings; fixed is a sequence of
        (cable index from 0, Lambda). warm: a nearby solution to start from, either (H, V, L0) or
        the ``warm`` of a previous result (enables the active-set Newton fast path); else the DK
        solution at lambda0. required: also compute the smallest Lambda_max that reaches the
        target when it is reached with objective 'sum' (one more solve).
        """
        t0 = time.perf_counter()
        s = self.settings
        lm = s.lambda_max if lambda_max is None else float(lambda_max)
        obj = s.objective if objective is None else objective
        if obj not in OBJECTIVES:
            raise UsageError(f"objective: must be one of {', '.join(OBJECTIVES)}, got {obj!r}")
        if not (lm > 0):
            raise UsageError(f"lambda_max: must be > 0, got {lm!r}")
        fx = tuple(s.fixed if fixed is None else ((int(i), float(v)) for i, v in fixed))
        for i, lam in fx:
            if not 0 <= i < self.robot.n:
                raise UsageError(f"fix: cable number must be in 1..{self.robot.n}, got {i + 1}")
            if not (math.isfinite(lam) and lam > 0):
                raise UsageError(f"fix: aspect ratio of cable {i + 1} must be a finite number > 0")
        target = np.asarray(target, dtype=float).reshape(-1)
        if target.shape != (2,) or not np.all(np.isfinite(target)):
            raise UsageError("target: must be two finite numbers X Y")
        tgt = (float(target[0]), float(target[1]))
        base = dict(target=tgt, lambda_max=lm, objective=obj, fixed=fx, robot=self.robot)

        why = reachability_precheck(self.robot, target)
        if why is not None:
            return InverseResult(IKStatus.UNREACHABLE, reason=why, solve_time=time.perf_counter() - t0, **base)
        for i, lam in fx:
            if lam > lm * (1 + BOUND_TOL):
                return InverseResult(IKStatus.UNREACHABLE, required_lambda=None, solve_time=time.perf_counter() - t0,
                                     reason=f"cable {i + 1} is fixed at Lambda = {lam:g} > lambda_max", **base)

        starts = [warm] if warm is not None else []
        starts.append(None)  # the DK warm start, computed only when needed
        iters = 0
        best = None
        last_status = None
        for start in starts:
            if start is None:
                start = self.warm_start(target)
            sol, ver, active, ok = self._verified(target, obj, lm, fx, start)
            iters += sol.iterations
            if ok:
                best = (sol, ver, active, start)
                break
            last_status = sol.status
        if best is not None:
            return self._reached(*best[:3], iters, t0, base, required, best[3])

        # Not reached from the given starts. The NLP is not convex: before calling the target
        # unreachable, try the other objective's landscape at the same bound, then restart from it.
        other = "sum" if obj == "max" else "max"
        alt, _, _, alt_ok = self._verified(target, other, lm, fx, self.warm_start(target))
        iters += alt.iterations
        if alt_ok:
            sol, ver, active, ok = self._verified(target, obj, lm, fx, alt.raw)
            iters += sol.iterations
            if ok:
                return self._reached(sol, ver, active, iters, t0, base, required)

        # IPOPT can run away (iteration limit) on robots whose soft cables allow large internal
        # forces: retry inside artificial tension caps; an optimum with every such cap inactive is
        # an optimum of the original problem, which is then re-solved from it.
        # (Local infeasibility is suspect only without a sag bound, which could cause it.)
        if last_status is not SolverStatus.INFEASIBLE or math.isinf(lm):
            found = self._bounded(target, obj, lm, fx)
            iters += found[1]
            if found[0] is not None:
                return self._reached(*found[0][:3], iters, t0, base, required)

        # Not reached within the bound: find the smallest Lambda_max that reaches it.
        req, it, rq_status, rq_raw = self._required(target, fx, None, want_raw=True)
        iters += it
        if req is not None and req > lm * (1 + BOUND_TOL):
            return InverseResult(IKStatus.UNREACHABLE, required_lambda=req, solver_status=rq_status,
                                 iterations=iters, solve_time=time.perf_counter() - t0,
                                 reason=f"the smallest sag that reaches it, {req:.6g}, exceeds lambda_max", **base)
        if req is not None:
            # Feasible after all: restart the requested problem from the min-max solution.
            sol, ver, active, ok = self._verified(target, obj, lm, fx, rq_raw)
            iters += sol.iterations
            if ok:
                return self._reached(sol, ver, active, iters, t0, base, required_lambda=req)
            last_status = sol.status
        elif rq_status is SolverStatus.INFEASIBLE and rq_raw == "bounds":
            return InverseResult(IKStatus.UNREACHABLE, required_lambda=None, solver_status=rq_status,
                                 iterations=iters, solve_time=time.perf_counter() - t0,
                                 reason="the length bounds contradict each other (prescribed lengths "
                                        "against the tension caps)", **base)
        elif rq_status is SolverStatus.INFEASIBLE:
            # IPOPT's local infeasibility is no proof (the NLP is not convex): not 'unreachable'
            return InverseResult(IKStatus.FAILED, solver_status=rq_status, iterations=iters,
                                 solve_time=time.perf_counter() - t0,
                                 reason="IPOPT reports the constraints locally infeasible from every start; "
                                        "that is no proof that the target is unreachable", **base)
        return InverseResult(IKStatus.FAILED, solver_status=last_status, iterations=iters,
                             solve_time=time.perf_counter() - t0,
                             reason="no verified solution from any start", **base)

    def _bounded(self, target, obj, lm, fx, factors=(10.0, 1e3)):
        """Solve inside artificial tension caps (factor x the weight carried); when the capped
        optimum has every artificial cap inactive, re-solve the original problem from it.
        Returns ((sol, ver, active, ok) or None, iterations)."""
        iters, n = 0, self.robot.n
        orig = self._problem(np.asarray(target, dtype=float), lm, obj, fx)
        lo = orig["lbx"][2 * n:3 * n]
        for c in factors:
            sol, _, _, ok = self._verified(target, obj, lm, fx, self.warm_start(target), trust_cap=c)
            iters += sol.iterations
            if not ok:
                continue
            H, V, _ = sol.raw
            lo_c = sol.prob["lbx"][2 * n:3 * n]
            if np.any(np.hypot(H, V) >= c * sol.prob["Fr"] * (1 - 1e-6)) or \
                    np.any((sol.x[2 * n:3 * n] <= lo_c * (1 + 1e-6)) & (lo_c > lo)):
                continue  # a cap (or the length bound it implies) holds the optimum
            out = self._verified(target, obj, lm, fx, sol.raw)
            iters += out[0].iterations
            if out[3]:
                return out, iters
            # The capped optimum satisfies the original problem's optimality conditions as it is
            # (the caps are its only extra constraints, inactive with zero multipliers): keep it,
            # checked against the original bounds.
            ver, ok2, active = self._check(target, sol.raw, orig)
            if ok2:
                return (replace(sol, prob=orig), ver, active, True), iters
        return None, iters

    def _required(self, target, fx, start, want_raw: bool = False):
        """Smallest Lambda_max reaching the target: the 'max' NLP without the sag bound.

        The NLP is not convex, so this is the best of local optima: from ``start`` if given (a
        solution, whose largest Lambda it can only improve on), else from the DK start and from the
        'sum' optimum without sag bound (a different landscape), then further DK starts until one
        converges. It is an upper bound on the global minimum, exact where the optimum is unique.
        """
        iters, statuses, methods, best = 0, [], [], None

        def attempt(st):
            nonlocal iters, best
            sol, _, _, ok = self._verified(target, "max", math.inf, fx, st)
            iters += sol.iterations
            statuses.append(sol.status)
            methods.append(sol.method)
            if ok:
                req = float(np.max(sol.raw[2] / sol.prob["l"]))
                if best is None or req < best[0]:
                    best = (req, sol)

        if start is not None:
            attempt(start)
        else:
            attempt(self.warm_start(target))
            alt, _, _, alt_ok = self._verified(target, "sum", math.inf, fx, self.warm_start(target))
            iters += alt.iterations
            if alt_ok:
                attempt(alt.raw)
        for lam0 in RESTART_LAMBDA0:
            if best is not None:
                break
            attempt(self.warm_start(target, lam0))
        if best is None:
            found, it = self._bounded(target, "max", math.inf, fx)
            iters += it
            if found is not None:
                best = (float(np.max(found[0].raw[2] / found[0].prob["l"])), found[0])
        if best is not None:
            req, sol = best
            return (req, iters, sol.status, sol.raw) if want_raw else (req, iters)
        agg = SolverStatus.INFEASIBLE if all(s is SolverStatus.INFEASIBLE for s in statuses) else statuses[-1]
        # with want_raw, the last item says whether the infeasibility is proven ("bounds": an empty box)
        proof = "bounds" if agg is SolverStatus.INFEASIBLE and all(m == "bounds" for m in methods) else None
        return (None, iters, agg, proof) if want_raw else (None, iters)

    def _reached(self, sol: _Sol, ver, active, iters, t0, base, required: bool = False, start=None,
                 required_lambda: float | None = None) -> InverseResult:
        """The reached result of a verified solve, with ``required_lambda``: given, or the largest
        Lambda of a 'max' optimum without prescribed cables, or (``required``) computed."""
        H, V, L0 = sol.raw
        req = required_lambda
        if req is None and base["objective"] == "max" and not base["fixed"]:
            req = float(np.max(L0 / sol.prob["l"]))
        elif req is None and required:
            req, it = self._required(np.asarray(base["target"], dtype=float), base["fixed"], sol.raw)
            iters += it
        cables, eig = self.direct.describe(H, V, L0, base["target"])  # verified in _check
        warm = self._warm_of(sol, base["objective"], base["fixed"], base["lambda_max"], base["target"], start)
        return InverseResult(IKStatus.REACHED, cables=cables, position=np.asarray(base["target"], dtype=float),
                             required_lambda=req, verification=ver, stable=bool(np.all(eig > 0)),
                             stiffness_eigenvalues=eig, active=active, solver_status=sol.status,
                             iterations=iters, solve_time=time.perf_counter() - t0, raw=(H, V, L0),
                             method=sol.method, warm=warm, **base)


def solve_inverse(robot: Robot, target, settings: InverseSettings | None = None, **kw) -> InverseResult:
    """Convenience wrapper: ``InverseSolver(robot, settings).solve(target, **kw)``."""
    return InverseSolver(robot, settings).solve(target, **kw)
