"""The planar sweep's solvers, one per robot and settings in each thread of each process (workers
receive pickled copies; a solver's CasADi objects and buffers must not be shared between threads):
the IK solver, the C step's column solver (``track.Column``) and the straight-cable solver."""
from __future__ import annotations

import threading

from cdpm_nlp.compiled import jit
from cdpm_nlp.inverse.scan import InverseSolver
from cdpm_nlp.model.robot import Scenario
from cdpm_nlp.straight.paper import SagCostSolver
from cdpm_nlp.workspace.grid_point import SweepSettings
from cdpm_nlp.workspace.track import Column

_SOLVERS = threading.local()


def solver_for(scenario: Scenario) -> InverseSolver:
    """This thread's IK solver of the scenario's robot and inverse settings."""
    key = (scenario.robot, scenario.inverse)
    cached = getattr(_SOLVERS, "entry", None)
    if cached is None or cached[0] != key:
        with jit.BUILD_LOCK:
            _SOLVERS.entry = (key, InverseSolver(scenario.robot, scenario.inverse))
    return _SOLVERS.entry[1]


def column_for(scenario: Scenario, settings: SweepSettings, sides) -> Column:
    """The C step's column solver (``track.Column``), cached like ``solver_for``."""
    key = (scenario.robot, scenario.inverse, settings, sides)
    cached = getattr(_SOLVERS, "column", None)
    if cached is None or cached[0] != key:
        solver = solver_for(scenario)
        with jit.BUILD_LOCK:
            _SOLVERS.column = (key, Column(solver, settings, sides))
    return _SOLVERS.column[1]


def sag_for(scenario: Scenario) -> SagCostSolver:
    """The straight-cable solver of ``sagcost``, cached like ``solver_for``."""
    key = (scenario.robot, scenario.inverse)
    cached = getattr(_SOLVERS, "sag", None)
    if cached is None or cached[0] != key:
        with jit.BUILD_LOCK:
            _SOLVERS.sag = (key, SagCostSolver(scenario.robot, scenario.inverse))
    return _SOLVERS.sag[1]
