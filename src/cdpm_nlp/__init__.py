"""cdpm_nlp: exact positioning of planar cable-driven parallel manipulators with heavy, elastic,
sagging cables (Irvine's elastic catenary), direct kinematics and sag-bounded inverse kinematics
as a CasADi/IPOPT NLP."""
from . import jit
from .direct import CableState, DirectResult, DirectSolver, lengths_from_trial, solve_direct
from .errors import CdpmError, OutputError, ScenarioError, UsageError
from .inverse import InverseResult, InverseSolver, reachability_precheck, solve_inverse
from .robot import Cable, InverseSettings, Robot, Scenario, WorkspaceGrid
from .scenario import load_scenario, parse_scenario
from .status import IKStatus, SolverStatus

__version__ = "0.1.0"

__all__ = [
    "Cable", "CableState", "CdpmError", "DirectResult", "DirectSolver", "IKStatus", "InverseResult",
    "InverseSettings", "InverseSolver", "OutputError", "Robot", "Scenario", "ScenarioError",
    "SolverStatus", "UsageError", "WorkspaceGrid", "jit", "lengths_from_trial", "load_scenario",
    "parse_scenario", "reachability_precheck", "solve_direct", "solve_inverse", "__version__",
]
