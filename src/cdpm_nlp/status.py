"""The solver-failure policy: IPOPT's return status mapped to a small enum, and IK outcomes."""
from __future__ import annotations

from enum import Enum


class SolverStatus(str, Enum):
    """What the NLP solver said, before any verification."""

    CONVERGED = "converged"  # Solve_Succeeded
    ACCEPTABLE = "acceptable"  # Solved_To_Acceptable_Level: NOT a success in this tool
    INFEASIBLE = "infeasible"  # locally infeasible (a certificate only for the local region)
    ITERATION_LIMIT = "iteration_limit"
    DIVERGED = "diverged"
    ERROR = "error"  # evaluation errors, restoration failure, anything else


_IPOPT = {
    "Solve_Succeeded": SolverStatus.CONVERGED,
    "Solved_To_Acceptable_Level": SolverStatus.ACCEPTABLE,
    "Infeasible_Problem_Detected": SolverStatus.INFEASIBLE,
    "Maximum_Iterations_Exceeded": SolverStatus.ITERATION_LIMIT,
    "Maximum_CpuTime_Exceeded": SolverStatus.ITERATION_LIMIT,
    "Maximum_WallTime_Exceeded": SolverStatus.ITERATION_LIMIT,
    "Diverging_Iterates": SolverStatus.DIVERGED,
}


def from_ipopt(return_status: str) -> SolverStatus:
    """Map IPOPT's ``return_status`` string to a SolverStatus (unknown strings are errors)."""
    return _IPOPT.get(return_status, SolverStatus.ERROR)


class IKStatus(str, Enum):
    """Outcome of an inverse solve, decided only after independent verification."""

    REACHED = "reached"
    UNREACHABLE = "unreachable"
    FAILED = "failed"
