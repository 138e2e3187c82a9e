"""The ``path`` command and ``ik --targets`` (planar point mass; ``cli_body_path`` for body robots)."""
from __future__ import annotations

import sys
from pathlib import Path

from cdpm_nlp.cli.common import _announce_compiling, _body, _check_out, _exit_of, _planar_only, _retire_stale, _say, _slug
from cdpm_nlp.errors import UsageError
from cdpm_nlp.io import to_json


def _ik_targets(args, sc, fixed) -> int:
    """ik --targets FILE.csv: one row per target (targets.csv in --out, else stdout)."""
    from cdpm_nlp.io import write_text
    from cdpm_nlp.reports.path import targets_csv
    from cdpm_nlp.paths.follow import solve_targets
    from cdpm_nlp.model.paths import PLANAR_AXES, read_targets_csv

    for flag, given in (("--json", args.json), ("--plot", args.plot is not None), ("--csv", args.csv is not None)):
        if given:
            raise UsageError(f"{flag}: not with --targets (its output is one CSV row per target)")
    points = read_targets_csv(args.targets, PLANAR_AXES)  # every row checked before anything is solved
    out = None
    if args.out is not None:
        out = Path(args.out)
        _check_out(out, ("targets.csv",))
    say = _say(args)
    _announce_compiling(args)
    say(f"solving {len(points)} targets...")
    run = solve_targets(sc.robot, sc.inverse, points, objective=args.objective, lambda_max=args.lambda_max,
                        fixed=fixed, sag_cost=not args.no_sag_cost, say=say)
    text = targets_csv(run, PLANAR_AXES)
    for g in run.sag_gaps() or []:
        say(f"sag_error_m empty at {g['samples']} reached targets (the first in row {g['first_sample'] + 1}): "
            f"{g['reason']}")
    c = run.counts
    if out is not None:
        write_text(out / "targets.csv", text)
        if not args.quiet:
            print(f"{sc.name}: {len(points)} targets: {c['reached']} reached, {c['unreachable']} unreachable, "
                  f"{c['failed']} failed; wrote {out / 'targets.csv'}")
    else:
        sys.stdout.write(text)
        say(f"{len(points)} targets: {c['reached']} reached, {c['unreachable']} unreachable, {c['failed']} failed")
    return _exit_of(c)


def path_samples(args, sc, read_csv=None):
    """(name, source, spec, samples, rate [Hz] or None, extra) of the PATH argument: a scenario path
    or a CSV file; ``read_csv(file) -> (samples, extra)`` reads a CSV path (default: the planar
    columns t, x, y; extra None)."""
    from cdpm_nlp.model.paths import DEFAULT_RATE, PLANAR_AXES, check_rate, read_path_csv, sample_path

    text = args.path
    if text.lower().endswith(".csv") or "/" in text or "\\" in text:
        if args.rate is not None:
            raise UsageError("--rate: a CSV path is solved at its own times t (give --rate only for a scenario path)")
        samples, extra = read_csv(text) if read_csv is not None else (read_path_csv(text, PLANAR_AXES), None)
        return _slug(Path(text).stem), text, None, samples, None, extra
    if text not in sc.paths:
        known = ", ".join(sc.paths) if sc.paths else "none"
        raise UsageError(f"PATH: no path named {text!r} in the scenario (its paths: {known}); a CSV file "
                         "needs a name ending in .csv")
    spec = sc.paths[text]
    rate = check_rate(DEFAULT_RATE if args.rate is None else args.rate)
    return text, "scenario", spec, sample_path(spec, rate), rate, None


def path_out(args, sc, name: str) -> Path:
    """The path report's folder, checked: never one holding a reproduction or a workspace report."""
    from cdpm_nlp.reports.path import PATH_FILES
    from cdpm_nlp.reports.paper import TIMINGS

    out = Path(args.out) if args.out else Path("results") / f"{_slug(sc.name)}-path-{_slug(name)}"
    _check_out(out, (*PATH_FILES, TIMINGS))
    for other, what in (("run.json", "a reproduction written by `cdpm-nlp run`"),
                        ("workspace.json", "a workspace report")):
        if (out / other).exists():
            raise UsageError(f"--out: {out} holds {what} ({other}); the path report would replace its report.md: "
                             "choose another folder")
    return out


def cmd_path(args) -> int:
    from cdpm_nlp.reports.path import path_metadata, write_path_report
    from cdpm_nlp.paths.follow import solve_path
    from cdpm_nlp.model.scenario import load_scenario

    sc = load_scenario(args.scenario)
    if _body(sc):
        from cdpm_nlp.cli import pose_path as cli_body_path

        return cli_body_path.path(args, sc, _say(args))
    _planar_only(args, sc, ("free_orientation", "orientation_bound"))
    name, source, spec, samples, rate, _ = path_samples(args, sc)
    out = path_out(args, sc, name)
    say = _say(args)
    _announce_compiling(args)
    T = float(samples.t[-1] - samples.t[0])
    say(f"path {name}: {len(samples)} samples over {T:.6g} s; solving...")
    run = solve_path(sc.robot, sc.inverse, samples, name=name, source=source, spec=spec, objective=args.objective,
                     sag_cost=not args.no_sag_cost, rate_hz=rate, say=say)
    say(f"writing report to {out}/...")
    files = write_path_report(sc, run, out)  # written only once every sample is solved
    _retire_stale(out, "path")
    if args.json:
        print(to_json(path_metadata(sc, run), indent=2))
    elif not args.quiet:
        print_path_summary(sc.name, name, run, out, files)
    return _exit_of(run.counts)


def print_path_summary(scenario: str, name: str, run, out: Path, files) -> None:
    """The text summary of a solved path (planar or body robot): counts, stretches, flagged steps."""
    sm = run.summary()
    print(f"{scenario} path {name}: {sm['samples']} samples, {sm['reached']} reached, {sm['unreachable']} "
          f"unreachable, {sm['failed']} failed; {len(sm['flagged_steps'])} flagged steps; "
          f"{run.wall_time:.2f} s ({sm['samples'] / max(run.wall_time, 1e-12):.0f} samples/s)")
    for st in sm["stretches"]:
        print(f"  {st['status']} from t = {st['start_t_s']:.6g} s to {st['end_t_s']:.6g} s "
              f"({st['samples']} samples): {st['reason']}")
    for g in sm.get("sag_error_missing") or []:
        print(f"  sag_error_m empty at {g['samples']} reached samples (the first at t = {g['first_t_s']:.6g} s): "
              f"{g['reason']}")
    for f in sm["flagged_steps"][:10]:
        print(f"  possible branch jump from t = {f['from_t_s']:.6g} s to {f['to_t_s']:.6g} s "
              f"(cables {', '.join(map(str, f['cables']))})")
    if len(sm["flagged_steps"]) > 10:
        print(f"  ... and {len(sm['flagged_steps']) - 10} more flagged steps (see {out / 'report.md'})")
    print(f"wrote {len(files)} files to {out}/")
