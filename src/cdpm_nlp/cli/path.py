"""The command ``path`` for every robot kind: a scenario's path or a CSV file of samples, solved
sample by sample from the previous one, with exact rates and the branch check (exit codes as in
``cli.main``)."""
from __future__ import annotations

from pathlib import Path

from cdpm_nlp.cli.common import _announce_compiling, _check_out, _exit_of, _retire_stale, _say, _slug
from cdpm_nlp.errors import UsageError
from cdpm_nlp.io import to_json


def path_samples(args, sc):
    """(name, samples or a scenario path's name, angles [rad] or None) of the PATH argument."""
    from cdpm_nlp.cli.poses import path_csv

    text = args.path
    if text.lower().endswith(".csv") or "/" in text or "\\" in text:
        if args.rate is not None:
            raise UsageError("--rate: a CSV path is solved at its own times t (give --rate only for a scenario path)")
        samples, angles = path_csv(text, sc.robot)
        return _slug(Path(text).stem), text, samples, angles
    if text not in sc.paths:
        known = ", ".join(sc.paths) if sc.paths else "none"
        raise UsageError(f"PATH: no path named {text!r} in the scenario (its paths: {known}); a CSV file "
                         "needs a name ending in .csv")
    return text, "scenario", None, None


def path_out(args, sc, name: str) -> Path:
    """The path report's folder, checked: never one holding a reproduction or a workspace report."""
    from cdpm_nlp.reports.timings import TIMINGS
    from cdpm_nlp.reports.path import PATH_FILES

    out = Path(args.out) if args.out else Path("results") / f"{_slug(sc.name)}-path-{_slug(name)}"
    _check_out(out, (*PATH_FILES, TIMINGS))
    for other, what in (("run.json", "a reproduction written by `cdpm-nlp run`"),
                        ("workspace.json", "a workspace report")):
        if (out / other).exists():
            raise UsageError(f"--out: {out} holds {what} ({other}); the path report would replace its report.md: "
                             "choose another folder")
    return out


def cmd_path(args) -> int:
    import math

    from cdpm_nlp.model.paths import DEFAULT_RATE, check_rate
    from cdpm_nlp.model.scenario import load_scenario
    from cdpm_nlp.paths import solve_path
    from cdpm_nlp.reports.path import path_metadata, write_path_report

    sc = load_scenario(args.scenario)
    r = sc.robot
    if (args.free_orientation or args.orientation_bound is not None) and not r.rigid:
        raise UsageError(f"--{'free-orientation' if args.free_orientation else 'orientation-bound'}: a point-mass "
                         "end-effector has no orientation")
    if args.orientation_bound is not None and not args.free_orientation:
        raise UsageError("--orientation-bound: goes with --free-orientation")
    name, source, samples, angles = path_samples(args, sc)
    if angles is not None and args.free_orientation:
        raise UsageError("--free-orientation: the CSV path gives the orientation; give one or the other")
    rate = None if samples is not None else check_rate(DEFAULT_RATE if args.rate is None else args.rate)
    out = path_out(args, sc, name)
    say = _say(args)
    _announce_compiling(args)
    options = dict(objective=args.objective, sag_cost=not args.no_sag_cost, say=say)
    if not r.planar_point:
        bound = None if args.orientation_bound is None else math.radians(args.orientation_bound)
        options.update(angles=angles, free_orientation=args.free_orientation, orientation_bound=bound)
    spec = None
    if samples is None:
        from cdpm_nlp.model.paths import sample_path

        spec = sc.paths[name]
        samples = sample_path(spec, rate)
    say(f"path {name}: {len(samples)} samples over {float(samples.t[-1] - samples.t[0]):.6g} s; solving...")
    run = solve_path(sc, samples, name=name, source=source, spec=spec, rate_hz=rate, **options)
    say(f"writing report to {out}/...")
    files = write_path_report(sc, run, out)  # written only once every sample is solved
    _retire_stale(out, "path")
    if args.json:
        print(to_json(path_metadata(sc, run), indent=2))
    elif not args.quiet:
        print_path_summary(sc.name, name, run, out, files)
    return _exit_of(run.counts)


def print_path_summary(scenario: str, name: str, run, out: Path, files) -> None:
    """The text summary of a solved path: counts, stretches, flagged steps."""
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
    for j in (sm.get("jumps") or [])[:10]:
        big = max(range(len(j["cables"])), key=lambda i: abs(j["jump_m"][i]))
        print(f"  unavoidable jump between t = {j['from_t_s']:.6g} s and {j['to_t_s']:.6g} s (at t = "
              f"{j['at_t_s'][0]:.6g} s): cable {j['cables'][big]} by {j['jump_m'][big]:+.4g} m, a winch rate of "
              f"{j['required_rate_m_per_s'][big]:+.4g} m/s within the step; {j['reason']}")
    for f in [f for f in sm["flagged_steps"] if not f.get("unavoidable")][:10]:
        print(f"  possible branch jump from t = {f['from_t_s']:.6g} s to {f['to_t_s']:.6g} s "
              f"(cables {', '.join(map(str, f['cables']))})")
    if len(sm["flagged_steps"]) > 10:
        print(f"  ... and {len(sm['flagged_steps']) - 10} more flagged steps (see {out / 'report.md'})")
    print(f"wrote {len(files)} files to {out}/")
