"""The ``path`` command for spatial robots and rigid platforms (``cli.py`` hands body scenarios
over here; exit codes as there)."""
from __future__ import annotations

import math

import numpy as np

from .body_scenario import BodyScenario
from .errors import UsageError
from .io import to_json


def _path_csv(path, robot) -> tuple:
    """A CSV path of a body robot: t [s], the position [m] and, for a rigid platform whose
    orientation does not follow from equilibrium, optionally its angles [deg]; (samples, angles
    [rad] or None)."""
    import csv
    from pathlib import Path

    from .paths import PLANAR_AXES, SPATIAL_AXES, PathSamples, read_table, velocities

    axes = SPATIAL_AXES if robot.dim == 3 else PLANAR_AXES
    names = ("theta_deg",) if robot.dim == 2 else ("roll_deg", "pitch_deg", "yaw_deg")
    try:
        with open(Path(path), newline="", encoding="utf-8") as f:
            head = {c.strip() for c in next(csv.reader(f), [])}
    except (OSError, UnicodeDecodeError, csv.Error):
        head = set()  # read_table reports the problem with the file
    with_angles = robot.rigid and bool(head & set(names))
    if with_angles and robot.orientation_from_equilibrium:
        raise UsageError(f"{path}: the orientation of this robot follows from equilibrium; give positions only")
    cols = ("t", *(a for a, _ in axes), *(names if with_angles else ()))
    data, rows = read_table(path, cols, "sample")
    t = data[:, 0]
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        raise UsageError(f"{path}: row {rows[k]}, column t: times must increase (t = {t[k]:g} s after {t[k - 1]:g} s)")
    pos = data[:, 1:1 + robot.dim]
    samples = PathSamples(t, pos, velocities(t, pos), None, axes, velocity_exact=False)
    return samples, (np.radians(data[:, 1 + robot.dim:]) if with_angles else None)


def path(args, sc: BodyScenario, slug, check_out, say) -> int:
    """`path` for a body robot: every sample from the previous one, exact rates, branch check."""
    from pathlib import Path

    from .body_path import solve_body_path
    from .body_path_report import body_path_metadata, write_body_path_report
    from .cli import _exit_of
    from .path_report import PATH_FILES
    from .paths import DEFAULT_RATE, check_rate, sample_path
    from .report import TIMINGS

    r = sc.robot
    if (args.free_orientation or args.orientation_bound is not None) and not r.rigid:
        raise UsageError(f"--{'free-orientation' if args.free_orientation else 'orientation-bound'}: a point-mass "
                         "end-effector has no orientation")
    if args.orientation_bound is not None and not args.free_orientation:
        raise UsageError("--orientation-bound: goes with --free-orientation")
    text, angles = args.path, None
    if text.lower().endswith(".csv") or "/" in text or "\\" in text:
        if args.rate is not None:
            raise UsageError("--rate: a CSV path is solved at its own times t (give --rate only for a scenario path)")
        samples, angles = _path_csv(text, r)
        if angles is not None and args.free_orientation:
            raise UsageError("--free-orientation: the CSV path gives the orientation; give one or the other")
        name, source, spec, rate = slug(Path(text).stem), text, None, None
    else:
        if text not in sc.paths:
            known = ", ".join(sc.paths) if sc.paths else "none"
            raise UsageError(f"PATH: no path named {text!r} in the scenario (its paths: {known}); a CSV file "
                             "needs a name ending in .csv")
        spec = sc.paths[text]
        rate = check_rate(DEFAULT_RATE if args.rate is None else args.rate)
        name, source, samples = text, "scenario", sample_path(spec, rate)
    out = Path(args.out) if args.out else Path("results") / f"{slug(sc.name)}-path-{slug(name)}"
    check_out(out, (*PATH_FILES, TIMINGS))
    for other, what in (("run.json", "a reproduction written by `cdpm-nlp run`"), ("workspace.json", "a workspace report")):
        if (out / other).exists():
            raise UsageError(f"--out: {out} holds {what} ({other}); the path report would replace its report.md: "
                             "choose another folder")
    say(f"path {name}: {len(samples)} samples over {float(samples.t[-1] - samples.t[0]):.6g} s; solving...")
    bound = None if args.orientation_bound is None else math.radians(args.orientation_bound)
    run = solve_body_path(r, sc.inverse, samples, angles, name=name, source=source, spec=spec,
                          objective=args.objective, sag_cost=not args.no_sag_cost, rate_hz=rate,
                          free_orientation=args.free_orientation, orientation_bound=bound, say=say)
    say(f"writing report to {out}/...")
    files = write_body_path_report(sc, run, out)
    if args.json:
        print(to_json(body_path_metadata(sc, run), indent=2))
    elif not args.quiet:
        sm = run.summary()
        print(f"{sc.name} path {name}: {sm['samples']} samples, {sm['reached']} reached, {sm['unreachable']} "
              f"unreachable, {sm['failed']} failed; {len(sm['flagged_steps'])} flagged steps; "
              f"{run.wall_time:.2f} s ({sm['samples'] / max(run.wall_time, 1e-12):.0f} samples/s)")
        for st in sm["stretches"]:
            print(f"  {st['status']} from t = {st['start_t_s']:.6g} s to {st['end_t_s']:.6g} s "
                  f"({st['samples']} samples): {st['reason']}")
        print(f"wrote {len(files)} files to {out}/")
    return _exit_of(run.counts)
