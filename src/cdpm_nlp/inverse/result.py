"""What an inverse solve returns: the result, the warm start it offers the next solve, and the
bookkeeping of one solve (its best verified answer so far)."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from cdpm_nlp.compiled import newton
from cdpm_nlp.direct.result import CableState, Outcome, point_mass_fields
from cdpm_nlp.model.robot import Robot
from cdpm_nlp.compiled.status import IKStatus, SolverStatus
from cdpm_nlp.statics.verify import Verification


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
    # of a Newton answer to the plain problem (no trust cap or branch rows, no vertical cable): the
    # KKT matrix of its active set at the solution (compiled.newton.NewtonResult.kkt), its x and problem data,
    # from which ``inverse.rates.length_rates`` takes its rates without rebuilding them
    kkt: tuple | None = field(default=None, repr=False, compare=False)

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
        s = newton.secant_factor(t0, self.target, target)
        if s is None:
            return self.raw, self.lam_g
        raw = tuple(a + s * (a - b) for a, b in zip(self.raw, raw0))
        return raw, self.lam_g + s * (self.lam_g - lam0)


@dataclass
class LocalSolution:
    status: SolverStatus
    raw: tuple[np.ndarray, np.ndarray, np.ndarray]
    prob: dict
    iterations: int
    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    method: str
    active: newton.ActiveSet | None = None  # known when a Newton method certified it
    feasible: bool = False  # the independent check holds (whether or not optimality was certified)
    kkt: tuple | None = None  # see WarmStart.kkt: (NewtonResult.kkt, x)


@dataclass(frozen=True)
class InverseResult(Outcome):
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
    required_lambda_bound: float | None = None  # a proven lower bound on it, where it is not computed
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
    optimal: bool = True  # False: a verified solution whose optimality no solver certified
    warm: WarmStart | None = field(default=None, repr=False)

    @property
    def reached(self) -> bool:
        return self.status is IKStatus.REACHED

    def cap_note(self) -> str:
        """One line when a 'sum' or 'max' answer sits at the default tension cap (max_strain * EA):
        those objectives pull cables taut, and the cap, not the task, then sets the tensions."""
        if self.objective == "tension" or not any("default cap" in a or "max_strain" in a for a in self.active):
            return ""
        return (f"objective '{self.objective}' put cables at the default tension cap max_strain*EA; "
                "objective 'tension' gives the least tensions that reach the target (--objective tension)")

    @property
    def aspect_ratios(self) -> np.ndarray:
        return np.array([c.aspect_ratio for c in self.cables])

    def to_dict(self) -> dict:
        def num(x):
            return None if x is None or not math.isfinite(x) else float(x)

        pose, cables = point_mass_fields(self.robot, self.position, self.cables)
        return {
            "status": self.status.value,
            "target": list(self.target),
            "target_orientation": None,
            "free_orientation": False,
            "lambda_max": num(self.lambda_max),
            "objective": self.objective,
            "fixed": {str(i): lam for i, lam in self.fixed},  # cable numbers from 1
            "required_lambda": num(self.required_lambda),
            "required_lambda_lower_bound": num(self.required_lambda_bound),
            "dimension": 2,
            "platform": "point",
            "position": None if self.position is None else [float(v) for v in self.position],
            **pose,
            "stable": self.stable,
            "stiffness_eigenvalues": None if self.stiffness_eigenvalues is None
            else [float(v) for v in self.stiffness_eigenvalues],
            "robot": self.robot.to_dict() if self.robot is not None else None,
            "cables": cables,
            "verification": None if self.verification is None else self.verification.to_dict(),
            "active_bounds": list(self.active),
            "reason": self.reason,
            "proof": "",
            "solver_status": None if self.solver_status is None else self.solver_status.value,
            "method": self.method,
            "optimal": self.optimal if self.status is IKStatus.REACHED else None,
            "iterations": self.iterations,
            "solve_time": self.solve_time,
        }


def objective_value(objective: str, raw, prob: dict, robot: Robot) -> float:
    """The objective of a solution (H, V, L0): sum or max of Lambda_i, or sum (T_i / M g)^2."""
    H, V, L0 = raw
    if objective == "tension":
        return float(np.sum(largest_tension(robot, prob["target"], H, V, L0) ** 2) / robot.weight**2)
    lam = L0 / prob["l"]
    return float(np.sum(lam) if objective == "sum" else np.max(lam))


def largest_tension(robot: Robot, target, H, V, L0) -> np.ndarray:
    """The largest tension along each cable [N]: at its higher end (d(N + N^2/2EA) = w dy)."""
    end_higher = np.asarray(target, dtype=float)[1] > robot.anchors[:, 1]
    return np.hypot(H, np.where(end_higher, robot.weight_per_length * L0 - V, V))


class Run:
    """The bookkeeping of one solve: iterations, the best verified answer so far, the last status."""

    def __init__(self, t0: float, base: dict) -> None:
        self.t0, self.base = t0, base
        self.iters = 0
        self.best = None
        self.value = math.inf
        self.feasible = None  # ((sol, ver, active, start), value) of the best uncertified verified point
        self.uncertified_lambda = math.inf  # the smallest largest-Lambda of a verified, uncertified 'max' solve
        self.status: SolverStatus | None = None

    def add(self, out, start=None) -> bool:
        """Count a verified solve ``out`` = (sol, verification, active, ok); keep it when it is the
        best answer so far by the objective. Returns ok."""
        sol, ver, active, ok = out
        self.iters += sol.iterations
        if not ok:
            self.status = sol.status
            if sol.feasible:  # verified, not certified optimal: kept apart, a last resort
                value = objective_value(self.base["objective"], sol.raw, sol.prob, self.base["robot"])
                if self.feasible is None or value < self.feasible[1]:
                    self.feasible = ((sol, ver, active, start), value)
            return False
        value = objective_value(self.base["objective"], sol.raw, sol.prob, self.base["robot"])
        if self.best is None or value < self.value * (1 - 1e-12):
            self.best, self.value = (sol, ver, active, start), value
        return True

    def unreachable(self, reason: str, required_lambda: float | None = None, status=None,
                    bound: float | None = None) -> InverseResult:
        return InverseResult(IKStatus.UNREACHABLE, required_lambda=required_lambda, solver_status=status,
                             required_lambda_bound=bound,
                             iterations=self.iters, solve_time=time.perf_counter() - self.t0, reason=reason,
                             **self.base)

    def failed(self, reason: str, status) -> InverseResult:
        if math.isfinite(self.uncertified_lambda):
            reason += (f"; without the sag bound a verified solution has largest Lambda {self.uncertified_lambda:.6g}, "
                       "but no solver certified that Lambda minimal (ill-conditioned there: typically a cable at its "
                       "minimum end tension next to its anchor's vertical)")
        return InverseResult(IKStatus.FAILED, solver_status=status, iterations=self.iters,
                             solve_time=time.perf_counter() - self.t0, reason=reason, **self.base)
