"""``solve_path``: a path of any robot kind, from a scenario's named path, a path description or
samples. The planar point mass follows its branch with the paper's strategy (``paths.follow``); every
other kind on the pose (``paths.pose``); both give a run with the same summary and files."""
from __future__ import annotations

from cdpm_nlp.errors import UsageError
from cdpm_nlp.model.paths import DEFAULT_RATE, PathSamples, PathSpec, check_rate, sample_path
from cdpm_nlp.model.scenario_types import Scenario


def solve_path(scenario, path, *, rate_hz: float | None = None, **options):
    """Solve ``path`` for ``scenario`` (from ``load_scenario``): the name of one of its paths, a
    ``PathSpec``, or ``PathSamples`` (times and positions, e.g. read from a CSV file). Scenario and
    spec paths are sampled at ``rate_hz`` [Hz] (default 100). ``options``: ``objective``,
    ``sag_cost``, and (spatial or rigid robots) ``angles``, ``free_orientation``, ``compiled``."""
    if not isinstance(scenario, Scenario):
        raise UsageError(f"solve_path: scenario must come from load_scenario, got {type(scenario).__name__}")
    kw = dict(name="path", source="samples", spec=None)
    if isinstance(path, str):
        if path not in scenario.paths:
            known = ", ".join(scenario.paths) or "none"
            raise UsageError(f"path: no path named {path!r} in the scenario (its paths: {known})")
        kw.update(name=path, source="scenario", spec=scenario.paths[path])
    elif isinstance(path, PathSpec):
        kw["spec"] = path
    elif not isinstance(path, PathSamples):
        raise UsageError(f"path: expected a path name, a PathSpec or PathSamples, got {type(path).__name__}")
    kw.update(options)
    if isinstance(path, PathSamples):
        samples, rate = path, rate_hz
    else:
        rate = check_rate(DEFAULT_RATE if rate_hz is None else rate_hz)
        samples = sample_path(kw["spec"], rate)
    if scenario.robot.planar_point:
        from cdpm_nlp.paths.follow import solve_path as planar

        return planar(scenario.robot, scenario.inverse, samples, rate_hz=rate, **kw)
    from cdpm_nlp.paths.pose import solve_body_path

    return solve_body_path(scenario.robot, scenario.inverse, samples, rate_hz=rate, **kw)

def solve_targets(scenario, targets, *, say=None, **options):
    """Independent targets of ``scenario``, each solved on its own: ``targets`` is a list of
    (position [m], angles [rad] or None). ``options``: ``objective``, ``lambda_max``, ``fixed``,
    ``sag_cost`` and (rigid platforms) ``free_orientation``, ``orientation_bound`` [rad]. The run
    has ``counts`` and ``sag_gaps()``; ``reports.path.targets_csv`` writes it."""
    import numpy as np

    if not isinstance(scenario, Scenario):
        raise UsageError(f"solve_targets: scenario must come from load_scenario, got {type(scenario).__name__}")
    if scenario.robot.planar_point:
        from cdpm_nlp.paths.follow import solve_targets as planar

        for key in ("free_orientation", "orientation_bound"):
            if options.pop(key, None):
                raise UsageError(f"{key}: a point-mass end-effector has no orientation")
        points = np.array([p for p, _ in targets], dtype=float).reshape(-1, 2)
        return planar(scenario.robot, scenario.inverse, points, say=say, **options)
    from cdpm_nlp.paths.pose_targets import solve_body_targets

    return solve_body_targets(scenario.robot, scenario.inverse, targets, **options)
