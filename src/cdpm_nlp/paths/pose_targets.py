"""Independent targets of a spatial robot or a rigid platform (``ik --targets``, the targets of
``run``): each solved on its own, and what ignoring sag costs at each (warm-started from the
previous target). The run is a ``paths.run.TargetsRun``, as the planar point mass's (with the
platform's angles, the answers and the sag costs)."""
from __future__ import annotations

from cdpm_nlp.compiled.status import check_interrupted
from cdpm_nlp.inverse.pose import BodyInverse
from cdpm_nlp.model.settings import InverseSettings
from cdpm_nlp.paths.run import TargetsRun, _empty, _record, sag_column


def targets_run(robot, results, costs=None, *, objective: str = "sum", lambda_max: float = 1.1,
                wall_time: float = 0.0) -> TargetsRun:
    """The run of solved targets: their answers (``InverseResult``) and sag costs (or None)."""
    K = len(results)
    arr = _empty(K, robot.n, robot.dim, costs is not None, robot.n_angles)
    for k, res in enumerate(results):
        arr["position"][k] = res.target
        _record(arr, k, res)
        a = res.angles if res.reached else (None if res.free_orientation else res.target_angles)
        if a is not None and robot.n_angles:
            arr["angles"][k] = a
    if costs is not None:  # computed already: the shared column takes the reached targets' ones
        sag_column(arr, lambda ok: [costs[k] for k in ok])
    return TargetsRun(**arr, wall_time=wall_time, objective=objective, lambda_max=lambda_max,
                      results=list(results), costs=None if costs is None else list(costs))


def solve_body_targets(robot, settings: InverseSettings | None, targets, *, objective: str | None = None,
                       lambda_max: float | None = None, fixed=None, free_orientation: bool = False,
                       orientation_bound: float | None = None, sag_cost: bool = True) -> TargetsRun:
    """``targets``: (position [m], angles [rad] or None) per target; ``orientation_bound`` [rad]."""
    import time

    settings = settings or InverseSettings()
    t0 = time.perf_counter()
    solver = BodyInverse(robot, settings)
    results = []
    for p, a in targets:
        results.append(solver.solve(p, a, lambda_max=lambda_max, objective=objective, fixed=fixed,
                                    free_orientation=free_orientation, orientation_bound=orientation_bound))
        check_interrupted()
    costs = None
    if sag_cost:
        from cdpm_nlp.straight.solver import SagCostSolver

        sag = SagCostSolver(robot, settings, free_orientation=free_orientation, orientation_bound=orientation_bound)
        costs, warm = [], None
        for p, a in targets:
            c, warm = sag.at(p, a, warm)
            costs.append(c)
    return targets_run(robot, results, costs, objective=settings.objective if objective is None else objective,
                       lambda_max=settings.lambda_max if lambda_max is None else lambda_max,
                       wall_time=time.perf_counter() - t0)
