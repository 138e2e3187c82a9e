"""The ``path`` command for spatial robots and rigid platforms (``cli.py`` hands body scenarios
over here; exit codes as there)."""
from __future__ import annotations

import math

import numpy as np

from cdpm_nlp.model.platform_scenario import BodyScenario
from cdpm_nlp.errors import UsageError
from cdpm_nlp.io import to_json


def _path_csv(path, robot) -> tuple:
    """A CSV path of a body robot: t [s], the position [m] and, for a rigid platform whose
    orientation does not follow from equilibrium, optionally its angles [deg]; (samples, angles
    [rad] or None)."""
    from cdpm_nlp.cli.pose import orientation_columns, pose_columns
    from cdpm_nlp.model.paths import PLANAR_AXES, SPATIAL_AXES, PathSamples, read_table, velocities

    axes = SPATIAL_AXES if robot.dim == 3 else PLANAR_AXES
    names = orientation_columns(path, robot)
    with_angles = bool(names)
    cols = ("t", *(a for a, _ in axes), *names)
    optional, skip = pose_columns(robot)
    data, rows = read_table(path, cols, "sample", () if names else optional, skip)
    t = data[:, 0]
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        raise UsageError(f"{path}: row {rows[k]}, column t: times must increase (t = {t[k]:g} s after {t[k - 1]:g} s)")
    pos = data[:, 1:1 + robot.dim]
    samples = PathSamples(t, pos, velocities(t, pos), None, axes, velocity_exact=False)
    return samples, (np.radians(data[:, 1 + robot.dim:]) if with_angles else None)


def path(args, sc: BodyScenario, say) -> int:
    """`path` for a body robot: every sample from the previous one, exact rates, branch check."""
    from cdpm_nlp.paths.pose import solve_body_path
    from cdpm_nlp.reports.pose_path import body_path_metadata, write_body_path_report
    from cdpm_nlp.cli.common import _exit_of, _retire_stale
    from cdpm_nlp.cli.path import path_out, path_samples, print_path_summary

    r = sc.robot
    if (args.free_orientation or args.orientation_bound is not None) and not r.rigid:
        raise UsageError(f"--{'free-orientation' if args.free_orientation else 'orientation-bound'}: a point-mass "
                         "end-effector has no orientation")
    if args.orientation_bound is not None and not args.free_orientation:
        raise UsageError("--orientation-bound: goes with --free-orientation")
    name, source, spec, samples, rate, angles = path_samples(args, sc, lambda text: _path_csv(text, r))
    if angles is not None and args.free_orientation:
        raise UsageError("--free-orientation: the CSV path gives the orientation; give one or the other")
    out = path_out(args, sc, name)
    say(f"path {name}: {len(samples)} samples over {float(samples.t[-1] - samples.t[0]):.6g} s; solving...")
    bound = None if args.orientation_bound is None else math.radians(args.orientation_bound)
    run = solve_body_path(r, sc.inverse, samples, angles, name=name, source=source, spec=spec,
                          objective=args.objective, sag_cost=not args.no_sag_cost, rate_hz=rate,
                          free_orientation=args.free_orientation, orientation_bound=bound, say=say)
    say(f"writing report to {out}/...")
    files = write_body_path_report(sc, run, out)
    _retire_stale(out, "path")
    if args.json:
        print(to_json(body_path_metadata(sc, run), indent=2))
    elif not args.quiet:
        print_path_summary(sc.name, name, run, out, files)
    return _exit_of(run.counts)
