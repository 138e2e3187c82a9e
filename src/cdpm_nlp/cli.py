"""Command-line interface: ``cdpm-nlp validate | dk | ik | workspace | run | path | export`` (the parser is in cli_args.py).

Exit codes: 0 success (solved / reached), 1 failed solve (or a result file that could not be
written), 2 bad input (one line ``cdpm-nlp: error: FIELD: reason``, nothing written), 3 unreachable
target, 130 interrupted. Progress lines go to stderr (``--quiet`` silences them), results to stdout.
Cables are numbered from 1 everywhere a user reads or writes them.
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .cli_args import (EXIT_FAILED, EXIT_INPUT, EXIT_INTERRUPT, EXIT_OK, EXIT_UNREACHABLE, build_parser, finite,
                       positive_int)
from .errors import CdpmError, ScenarioError, UsageError
from .io import folder_problem, to_json

__all__ = ["main", "build_parser", "EXIT_OK", "EXIT_FAILED", "EXIT_INPUT", "EXIT_UNREACHABLE", "EXIT_INTERRUPT"]


def _say(args) -> Callable[[str], None]:
    """A progress line on stderr, unless --quiet."""
    if getattr(args, "quiet", False):
        return lambda _msg: None

    def say(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    return say


def _announce_compiling(args) -> None:
    """Print a line before the first C compilation of the solver functions (a cold cache)."""
    from . import jit

    say = _say(args)
    jit.on_first_compile(lambda: say("compiling solver functions (first use, ~10 s; cached for later runs)..."))


def _slug(name: str) -> str:
    """A scenario name as a folder name (no separators, no '..')."""
    return re.sub(r"[^a-z0-9._-]+", "-", name.lower()).strip("-.") or "scenario"


def _check_out(out: Path, names) -> None:
    why = folder_problem(out, names)
    if why is not None:
        raise UsageError(f"--out: {why}")


def _fmt(x: float, width: int = 10) -> str:
    return f"{x:{width}.6g}"


def _print_cables(cables, hname: str = "H [N]") -> None:
    print(f"  {'cable':>5} {hname:>11} {'V [N]':>11} {'L0 [m]':>11} {'L [m]':>11} "
          f"{'T_end [N]':>11} {'T_anc [N]':>11} {'Lambda':>9}")
    for i, c in enumerate(cables, 1):
        print(f"  {i:>5} {c.H:11.5g} {c.V:11.5g} {c.L0:11.6g} {c.length:11.6g} "
              f"{c.tension_end:11.5g} {c.tension_anchor:11.5g} {c.aspect_ratio:9.5f}")


def _body(sc) -> bool:
    """A spatial robot or a rigid platform (``body_scenario``)."""
    from .body_scenario import BodyScenario

    return isinstance(sc, BodyScenario)


def _planar_only(args, sc, flags) -> None:
    """Flags of rigid platforms given for a planar point-mass robot: a usage error."""
    for f in flags:
        if getattr(args, f, None) not in (None, False):
            raise UsageError(f"--{f.replace('_', '-')}: {sc.name} is a point-mass robot (no orientation)")


def cmd_validate(args) -> int:
    from .scenario import load_scenario

    sc = load_scenario(args.scenario)
    if _body(sc):
        from . import cli_body

        return cli_body.validate(args, sc)
    extra = f", {len(sc.targets)} targets" if sc.targets else ""
    ws = f", workspace {sc.workspace.nx}x{sc.workspace.ny}" if sc.workspace else ""
    paths = f", {len(sc.paths)} path{'s' if len(sc.paths) != 1 else ''}" if sc.paths else ""
    print(f"{args.scenario}: ok ({sc.name}: {sc.robot.n} cables{extra}{ws}{paths})")
    return EXIT_OK


def cmd_dk(args) -> int:
    from .direct import DirectSolver, lengths_from_trial
    from .scenario import load_scenario

    sc = load_scenario(args.scenario)
    if _body(sc):
        from . import cli_body

        _announce_compiling(args)
        return cli_body.dk(args, sc)
    _planar_only(args, sc, ("orientation", "start"))
    robot = sc.robot
    if args.trial is not None and len(args.trial) != 2:
        raise UsageError(f"--trial: expected 2 coordinates (X Y) for this planar robot, got {len(args.trial)}")
    if args.lengths is not None:
        if len(args.lengths) != robot.n:
            raise UsageError(f"--lengths: expected {robot.n} values (one per cable), got {len(args.lengths)}")
        L0, trial = np.array(args.lengths), None
    else:
        lam0 = sc.inverse.lambda0 if args.lambda0 is None else args.lambda0
        trial = tuple(args.trial)
        L0 = lengths_from_trial(robot, trial, lam0)
    _check_files(args)
    _announce_compiling(args)
    res = DirectSolver(robot).solve(L0, trial=trial)
    if res.solved:
        _write_files(args, robot, res.cables, res.arrays(), res.position,
                     f"{sc.name}: DK, end-effector at ({res.position[0]:.6g}, {res.position[1]:.6g}) m")
    if args.json:
        print(to_json(res.to_dict()))
    else:
        if res.solved:
            print(f"{sc.name}: solved, end-effector at x = {res.position[0]:.9g} m, y = {res.position[1]:.9g} m "
                  f"({'stable' if res.stable else 'NOT stable'}, stiffness eigenvalues "
                  f"{res.stiffness_eigenvalues[0]:.4g}, {res.stiffness_eigenvalues[1]:.4g} N/m)")
            _print_cables(res.cables)
        else:
            print(f"{sc.name}: FAILED ({res.message})")
        print(f"  verification: max position error {res.verification.max_position_error:.2e} m, "
              f"equilibrium error {res.verification.equilibrium_error:.2e} (of the weight)")
    return EXIT_OK if res.solved else EXIT_FAILED


def _check_files(args) -> None:
    """--plot / --csv: the files must be writable, checked before solving (exit 2, nothing written)."""
    from .io import folder_problem

    for flag, name in (("--plot", args.plot), ("--csv", args.csv)):
        if name is None:
            continue
        p = Path(name)
        why = folder_problem(p.parent if str(p.parent) else Path("."), (p.name,))
        if why is None and p.is_dir():
            why = f"{p} is a folder"
        if why is not None:
            raise UsageError(f"{flag}: {why}")
        if flag == "--plot" and p.suffix.lower() != ".png":
            raise UsageError(f"--plot: the figure is a PNG file, got {name!r}")


CABLE_CSV = ("cable,anchor_x_m,anchor_y_m,H_N,V_N,L0_m,length_m,tension_anchor_N,tension_end_N,lambda")


def _write_files(args, robot, cables, raw, position, title: str) -> None:
    """The --csv and --plot outputs of one solution (written atomically)."""
    from .io import write_text

    if args.csv is not None:
        rows = [CABLE_CSV] + [",".join([str(i)] + [repr(float(v)) for v in (*robot.anchors[i - 1], c.H, c.V, c.L0,
                                                                              c.length, c.tension_anchor,
                                                                              c.tension_end, c.aspect_ratio)])
                              for i, c in enumerate(cables, 1)]
        write_text(args.csv, "\n".join(rows) + "\n")
    if args.plot is not None:
        from .plots import solution_figure

        solution_figure(robot, raw, position, Path(args.plot), title)


def _fixed(pairs, n: int) -> dict[int, float]:
    """--fix I=LAMBDA flags (accumulated over repeated flags) as {cable number from 1: Lambda}."""
    fixed: dict[int, float] = {}
    for i, lam in pairs:
        if not 1 <= i <= n:
            raise UsageError(f"--fix: cable number must be in 1..{n}, got {i}")
        if i in fixed:
            raise UsageError(f"--fix: cable {i} given twice")
        fixed[i] = lam
    if len(fixed) > n - 2:
        raise UsageError(f"--fix: at most {n}-2 = {n - 2} cables can be prescribed for this {n}-cable robot, "
                         f"got {len(fixed)}")
    return fixed


def cmd_ik(args) -> int:
    from .inverse import InverseSolver
    from .scenario import load_scenario
    from .status import IKStatus

    sc = load_scenario(args.scenario)
    if _body(sc):
        from . import cli_body
        from .body_ik_nlp import check_fixed

        fixed = None if args.fix is None else check_fixed(args.fix, sc.robot, "--fix")
        _announce_compiling(args)
        return cli_body.ik(args, sc, fixed)
    _planar_only(args, sc, ("orientation", "free_orientation", "orientation_bound"))
    if args.target is not None and len(args.target) != 2:
        raise UsageError(f"--target: expected 2 coordinates (X Y) for this planar robot, got {len(args.target)}")
    fixed = None if args.fix is None else _fixed(args.fix, sc.robot.n)
    if args.targets is not None:
        return _ik_targets(args, sc, fixed)
    for flag, given in (("--out", args.out is not None), ("--no-sag-cost", args.no_sag_cost)):
        if given:
            raise UsageError(f"{flag}: goes with --targets FILE.csv")
    _check_files(args)
    _announce_compiling(args)
    res = InverseSolver(sc.robot, sc.inverse).solve(tuple(args.target), lambda_max=args.lambda_max,
                                                     objective=args.objective, fixed=fixed)
    if res.reached:
        _write_files(args, sc.robot, res.cables, res.raw, res.position,
                     f"{sc.name}: IK at ({res.target[0]:g}, {res.target[1]:g}) m, objective {res.objective}")
    if args.json:
        print(to_json(res.to_dict()))
    else:
        tx, ty = res.target
        if res.reached:
            req = "" if res.required_lambda is None else f", required Lambda* = {res.required_lambda:.6g}"
            print(f"{sc.name}: target ({tx:g}, {ty:g}) m reached with Lambda <= {res.lambda_max:g} "
                  f"(objective {res.objective}{req})")
            _print_cables(res.cables)
            print(f"  verification: max position error {res.verification.max_position_error:.2e} m, "
                  f"equilibrium error {res.verification.equilibrium_error:.2e} (of the weight)")
            for a in res.active:
                print(f"  active bound: {a}")
            note = res.cap_note()
            if note:
                print(f"  note: {note}")
            if not res.optimal:
                print("  note: every equation and bound holds (verified), but no solver certified this point "
                      "optimal for the objective (an ill-conditioned optimum)")
        elif res.status is IKStatus.UNREACHABLE:
            req = (f"no Lambda_max reaches it ({res.reason})" if res.required_lambda is None
                   else f"the smallest Lambda_max that reaches it is {res.required_lambda:.6g}")
            print(f"{sc.name}: target ({tx:g}, {ty:g}) m UNREACHABLE with Lambda <= {res.lambda_max:g}: {req}")
        else:
            print(f"{sc.name}: target ({tx:g}, {ty:g}) m FAILED: {res.reason} (solver: "
                  f"{res.solver_status.value if res.solver_status else '-'})")
    return {IKStatus.REACHED: EXIT_OK, IKStatus.UNREACHABLE: EXIT_UNREACHABLE}.get(res.status, EXIT_FAILED)


def _exit_of(counts: dict) -> int:
    """0 every target or sample reached, 3 some unreachable (none failed), 1 some failed."""
    from .path_solve import exit_status

    return {"reached": EXIT_OK, "unreachable": EXIT_UNREACHABLE}.get(exit_status(counts), EXIT_FAILED)


def _ik_targets(args, sc, fixed) -> int:
    """ik --targets FILE.csv: one row per target (targets.csv in --out, else stdout)."""
    from .io import write_text
    from .path_report import targets_csv
    from .path_solve import solve_targets
    from .paths import PLANAR_AXES, read_targets_csv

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
    from .paths import DEFAULT_RATE, PLANAR_AXES, check_rate, read_path_csv, sample_path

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
    from .path_report import PATH_FILES
    from .report import TIMINGS

    out = Path(args.out) if args.out else Path("results") / f"{_slug(sc.name)}-path-{_slug(name)}"
    _check_out(out, (*PATH_FILES, TIMINGS))
    for other, what in (("run.json", "a reproduction written by `cdpm-nlp run`"),
                        ("workspace.json", "a workspace report")):
        if (out / other).exists():
            raise UsageError(f"--out: {out} holds {what} ({other}); the path report would replace its report.md: "
                             "choose another folder")
    return out


def cmd_path(args) -> int:
    from .path_report import path_metadata, write_path_report
    from .path_solve import solve_path
    from .scenario import load_scenario

    sc = load_scenario(args.scenario)
    if _body(sc):
        from . import cli_body_path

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
    for f in sm["flagged_steps"][:10]:
        print(f"  possible branch jump from t = {f['from_t_s']:.6g} s to {f['to_t_s']:.6g} s "
              f"(cables {', '.join(map(str, f['cables']))})")
    if len(sm["flagged_steps"]) > 10:
        print(f"  ... and {len(sm['flagged_steps']) - 10} more flagged steps (see {out / 'report.md'})")
    print(f"wrote {len(files)} files to {out}/")


def _grid(args, sc):
    from .robot import WorkspaceGrid

    if args.grid is None:
        if sc.workspace is None:
            raise UsageError("the scenario has no workspace block: give --grid X0 X1 NX Y0 Y1 NY")
        return sc.workspace
    names = ("X0", "X1", "NX", "Y0", "Y1", "NY")
    if len(args.grid) != 6:
        raise UsageError(f"--grid: expected 6 values X0 X1 NX Y0 Y1 NY for this planar robot, got {len(args.grid)}")
    vals = []
    for name, text in zip(names, args.grid):
        try:
            vals.append(positive_int(text) if name.startswith("N") else finite(text))
        except argparse.ArgumentTypeError as exc:
            raise UsageError(f"--grid {name}: {exc}") from None
    for ax, (a, b, n) in (("X", vals[0:3]), ("Y", vals[3:6])):
        if b < a:
            raise UsageError(f"--grid: {ax}1 = {b:g} is below {ax}0 = {a:g}")
        if a == b and n > 1:
            raise UsageError(f"--grid: {ax}0 = {ax}1 = {a:g} is a zero-width axis: N{ax} must be 1 there, got {n}")
        if a < b and n == 1:
            raise UsageError(f"--grid: N{ax} = 1 is a single point: give {ax}0 = {ax}1, or N{ax} >= 2")
    try:
        return WorkspaceGrid(vals[0], vals[1], vals[2], vals[3], vals[4], vals[5])
    except ScenarioError as exc:  # pragma: no cover - the checks above come first
        raise UsageError(f"--grid: {exc.reason}") from None


def cmd_workspace(args) -> int:
    from .report import TIMINGS, WORKSPACE_FILES, write_workspace_report
    from .scenario import load_scenario
    from .workspace import sweep

    sc = load_scenario(args.scenario)
    if _body(sc):
        from . import cli_body

        _announce_compiling(args)
        return cli_body.workspace(args, sc, _slug(sc.name), _check_out, _say(args))
    _planar_only(args, sc, ("orientation",))
    grid = _grid(args, sc)
    if args.executor == "dask" and not args.scheduler:
        raise UsageError("--executor dask needs --scheduler ADDRESS")
    if args.scheduler and args.executor != "dask":
        raise UsageError("--scheduler goes with --executor dask")
    # a folder of its own: the workspace report has a report.md too, and must never replace the
    # reproduction that `run` writes to results/<name>/
    out = Path(args.out) if args.out else Path("results") / f"{_slug(sc.name)}-workspace"
    _check_out(out, (*WORKSPACE_FILES, "report.md", TIMINGS))
    if (out / "run.json").exists():
        raise UsageError(f"--out: {out} holds a reproduction written by `cdpm-nlp run` (run.json); the workspace "
                         "report would replace its report.md: choose another folder")
    say = _say(args)
    _announce_compiling(args)
    say(f"workspace sweep: {grid.nx} x {grid.ny} = {grid.nx * grid.ny} targets...")
    from . import plots

    result = sweep(sc, grid, lambda_max=args.lambda_max, objective=args.objective, jobs=args.jobs,
                   executor=args.executor, scheduler=args.scheduler, progress=not args.quiet,
                   sag_cost=args.sag_cost, while_waiting=plots.preload)
    say(f"writing report to {out}/...")
    files = write_workspace_report(sc, result, out, result.jobs)  # written only once the sweep is complete
    if not args.quiet:
        print(result.summary_line())
        print(f"wrote {len(files)} files to {out}/")
    return EXIT_OK if result.counts.get("failed", 0) == 0 else EXIT_FAILED


RUN_FILES = ("report.md", "run.json", "positions.csv", "cables.csv", "configurations.png", "timings.json",
             "sag_cost.csv")


def cmd_run(args) -> int:
    from .report import WORKSPACE_FILES
    from .reproduce import run_scenario
    from .scenario import load_scenario

    sc = load_scenario(args.scenario)
    out = Path(args.out) if args.out else Path("results") / _slug(sc.name)
    if _body(sc):
        from . import cli_body

        _announce_compiling(args)
        return cli_body.run(args, sc, out, _check_out, _say(args))
    _check_out(out, (*RUN_FILES, *WORKSPACE_FILES))
    _announce_compiling(args)
    summary = run_scenario(sc, out, jobs=args.jobs, workspace=not args.no_workspace, progress=not args.quiet,
                           say=_say(args))
    if not args.quiet:
        for line in summary.lines:
            print(line)
        print(f"wrote {len(summary.files)} files to {out}/")
    return EXIT_OK if summary.ok else EXIT_FAILED


def cmd_export(args) -> int:
    from .export import DEFAULT_ITERATIONS, export_c, files_of
    from .scenario import load_scenario

    sc = load_scenario(args.scenario)
    body = _body(sc)
    if not body:
        if args.orientation is not None:
            raise UsageError("--orientation: a point-mass robot has no orientation")
        if args.start is not None and len(args.start) != 2:
            raise UsageError(f"--start: expected 2 coordinates X Y, got {len(args.start)}")
    else:
        from .export_body import start_pose

        start_pose(sc, args.start, args.orientation)  # bad input fails before any work
    out = Path(args.out)
    _check_out(out, files_of(sc.name))
    say = _say(args)
    _announce_compiling(args)
    say("solving the start target, generating C...")
    kw = dict(objective=args.objective, start=args.start, lambda_max=args.lambda_max,
              iterations=DEFAULT_ITERATIONS if args.iterations is None else args.iterations)
    if body:
        kw["orientation"] = args.orientation
    ex, paths = export_c(sc, out, **kw)
    if not args.quiet:
        b = ex.baked
        where = ", ".join(f"{v:g}" for v in ex.start)
        print(f"{sc.name}: C export, objective {b.objective}, Lambda_max {b.lambda_max:g}, at most {ex.iterations} "
              f"Newton iterations per step, state from the solution at ({where})"
              + (" (position [m], angles [rad])" if body and sc.robot.rigid else " m"))
        print(f"wrote {len(paths)} files to {out}/: {', '.join(p.name for p in paths)}")
    return EXIT_OK


COMMANDS = {"validate": cmd_validate, "dk": cmd_dk, "ik": cmd_ik, "workspace": cmd_workspace, "run": cmd_run,
            "path": cmd_path, "export": cmd_export}


def main(argv: Sequence[str] | None = None) -> int:
    from .io import output_batch
    from .status import ignore_late_interrupts, install_interrupt_handler

    program = argv is None  # the process is ours (not a call from Python code)
    install_interrupt_handler()
    try:
        args = build_parser().parse_args(argv)
        with output_batch(then=ignore_late_interrupts if program else None):  # all of the files, or none
            return COMMANDS[args.command](args)
    except CdpmError as exc:
        msg = " ".join(str(exc).split())  # one line, whatever the message holds
        print(f"cdpm-nlp: error: {msg}", file=sys.stderr)
        return EXIT_FAILED if type(exc).__name__ == "OutputError" else EXIT_INPUT
    except KeyboardInterrupt:
        print("cdpm-nlp: interrupted before the results were written; previous result files are unchanged",
              file=sys.stderr)
        return EXIT_INTERRUPT
    except BrokenPipeError:
        return EXIT_OK
    finally:
        if program:
            ignore_late_interrupts()
        jit = sys.modules.get(f"{__package__}.jit")
        if jit is not None:  # the notice belongs to this command only (main can be called in-process)
            jit.on_first_compile(None)


if __name__ == "__main__":
    sys.exit(main())
