"""``solve_path``: a path of any robot kind, from a scenario's named path, a path description or
samples. The planar point mass follows its branch with the paper's strategy (``paths.follow``); every
other kind on the pose (``paths.pose``); both give a run with the same summary and files."""
from __future__ import annotations

from cdpm_nlp.errors import UsageError
from cdpm_nlp.model.paths import DEFAULT_RATE, PathSamples, PathSpec, check_rate, sample_path
from cdpm_nlp.model.platform_scenario import BodyScenario
from cdpm_nlp.model.robot import Scenario


def solve_path(scenario, path, *, rate_hz: float | None = None, **options):
    """Solve ``path`` for ``scenario`` (from ``load_scenario``): the name of one of its paths, a
    ``PathSpec``, or ``PathSamples`` (times and positions, e.g. read from a CSV file). Scenario and
    spec paths are sampled at ``rate_hz`` [Hz] (default 100). ``options``: ``objective``,
    ``sag_cost``, and (spatial or rigid robots) ``angles``, ``free_orientation``, ``compiled``."""
    if not isinstance(scenario, (Scenario, BodyScenario)):
        raise UsageError(f"solve_path: scenario must come from load_scenario, got {type(scenario).__name__}")
    name, source, spec = "path", "samples", None
    if isinstance(path, str):
        if path not in scenario.paths:
            known = ", ".join(scenario.paths) or "none"
            raise UsageError(f"path: no path named {path!r} in the scenario (its paths: {known})")
        name, source, spec = path, "scenario", scenario.paths[path]
    elif isinstance(path, PathSpec):
        spec = path
    elif not isinstance(path, PathSamples):
        raise UsageError(f"path: expected a path name, a PathSpec or PathSamples, got {type(path).__name__}")
    if spec is not None:
        rate = check_rate(DEFAULT_RATE if rate_hz is None else rate_hz)
        samples = sample_path(spec, rate)
    else:
        rate, samples = rate_hz, path
    options.setdefault("name", name)
    if isinstance(scenario, Scenario):
        from cdpm_nlp.paths.follow import solve_path as planar

        return planar(scenario.robot, scenario.inverse, samples, source=source, spec=spec, rate_hz=rate, **options)
    from cdpm_nlp.paths.pose import solve_body_path

    return solve_body_path(scenario.robot, scenario.inverse, samples, source=source, spec=spec, rate_hz=rate,
                           **options)
