"""The planar sweep's solvers, one per robot and settings in each thread of each process (workers
receive pickled copies; a solver's CasADi objects and buffers must not be shared between threads):
the IK solver, the C step's column solver (``track.Column``) and the straight-cable solver."""
from __future__ import annotations

import threading

from cdpm_nlp.compiled import jit
from cdpm_nlp.inverse.scan import InverseSolver
from cdpm_nlp.model.scenario_types import Scenario
from cdpm_nlp.straight.solver import SagCostSolver
from cdpm_nlp.workspace.grid_point import SweepSettings
from cdpm_nlp.workspace.track import Column

_SOLVERS = threading.local()


def _cached(slot: str, key, build):
    """This thread's object in ``slot`` for ``key``, built (under the build lock) when the key changes."""
    cached = getattr(_SOLVERS, slot, None)
    if cached is None or cached[0] != key:
        with jit.BUILD_LOCK:  # re-entrant: a build may ask for another cached solver
            cached = (key, build())
            setattr(_SOLVERS, slot, cached)
    return cached[1]


def solver_for(scenario: Scenario) -> InverseSolver:
    """This thread's IK solver of the scenario's robot and inverse settings."""
    return _cached("entry", (scenario.robot, scenario.inverse), lambda: InverseSolver(scenario.robot, scenario.inverse))


def column_for(scenario: Scenario, settings: SweepSettings, sides) -> Column:
    """The C step's column solver (``track.Column``), cached like ``solver_for``."""
    return _cached("column", (scenario.robot, scenario.inverse, settings, sides),
                   lambda: Column(solver_for(scenario), settings, sides))


def sag_for(scenario: Scenario) -> SagCostSolver:
    """The straight-cable solver (``straight.solver``), cached like ``solver_for``."""
    return _cached("sag", (scenario.robot, scenario.inverse), lambda: SagCostSolver(scenario.robot, scenario.inverse))
