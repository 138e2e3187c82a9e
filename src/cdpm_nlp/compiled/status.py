"""The solver-failure policy: IPOPT's return status mapped to a small enum, and IK outcomes."""
from __future__ import annotations

import signal
import threading
from enum import Enum


class SolverStatus(str, Enum):
    """What the NLP solver said, before any verification."""

    CONVERGED = "converged"  # Solve_Succeeded
    ACCEPTABLE = "acceptable"  # Solved_To_Acceptable_Level: NOT a success in this tool
    INFEASIBLE = "infeasible"  # locally infeasible (a certificate only for the local region)
    ITERATION_LIMIT = "iteration_limit"
    DIVERGED = "diverged"
    ERROR = "error"  # evaluation errors, restoration failure, anything else

    def __str__(self) -> str:
        return self.value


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

    def __str__(self) -> str:
        return self.value


# Ctrl-C inside IPOPT is caught by CasADi and comes back as "NonIpopt_Exception_Thrown"; a handler
# that records the signal lets the solvers turn it back into KeyboardInterrupt. (The CLI process
# itself ends at once on Ctrl-C instead: ``shutdown.take_over``.)
INTERRUPTED = threading.Event()


def install_interrupt_handler() -> None:
    """Route SIGINT through INTERRUPTED, raising KeyboardInterrupt (call from the main thread, e.g.
    ``cli.main.main`` called from Python; a no-op in the CLI process, which ``shutdown`` owns)."""
    from cdpm_nlp.shutdown import raise_on_interrupt

    raise_on_interrupt()


def ignore_late_interrupts() -> None:
    """After a command's results are written: a Ctrl-C can no longer interrupt anything, so it
    must not turn the exit into a traceback either (call from the main thread)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def check_interrupted() -> None:
    """Raise KeyboardInterrupt if SIGINT arrived while a solver held the thread."""
    if INTERRUPTED.is_set():
        raise KeyboardInterrupt
