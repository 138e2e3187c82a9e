"""Independent targets of a spatial robot or a rigid platform (``ik --targets``): each solved on its
own, and what ignoring sag costs at each (warm-started from the previous target)."""
from __future__ import annotations

from dataclasses import dataclass

from cdpm_nlp.compiled.status import IKStatus, check_interrupted
from cdpm_nlp.inverse.pose import BodyInverse
from cdpm_nlp.model.robot import InverseSettings


@dataclass
class BodyTargetsRun:
    """The answers per target (``BodyInverseResult``) and, with the sag cost, its ``BodySagCost``."""

    results: list
    costs: list | None = None

    @property
    def counts(self) -> dict[str, int]:
        return {s.value: sum(r.status is s for r in self.results) for s in IKStatus}

    def sag_gaps(self) -> list[dict] | None:
        from cdpm_nlp.paths.run import sag_gaps

        if self.costs is None:
            return None
        return sag_gaps([r.reached for r in self.results], [c.error for c in self.costs],
                        [c.reason for c in self.costs])


def solve_body_targets(robot, settings: InverseSettings | None, targets, *, objective: str | None = None,
                       lambda_max: float | None = None, fixed=None, free_orientation: bool = False,
                       orientation_bound: float | None = None, sag_cost: bool = True) -> BodyTargetsRun:
    """``targets``: (position [m], angles [rad] or None) per target; ``orientation_bound`` [rad]."""
    solver = BodyInverse(robot, settings)
    results = []
    for p, a in targets:
        results.append(solver.solve(p, a, lambda_max=lambda_max, objective=objective, fixed=fixed,
                                    free_orientation=free_orientation, orientation_bound=orientation_bound))
        check_interrupted()
    costs = None
    if sag_cost:
        from cdpm_nlp.straight.pose import BodySagCostSolver

        sag = BodySagCostSolver(robot, settings, free_orientation=free_orientation, orientation_bound=orientation_bound)
        costs, warm = [], None
        for p, a in targets:
            c, warm = sag.at(p, a, warm)
            costs.append(c)
    return BodyTargetsRun(results, costs)
