"""Command-line interface: ``cdpm-nlp validate | dk | ik | workspace | run | path | export`` (the parser is in cli_args.py).

Exit codes: 0 success (solved / reached), 1 failed solve (or a result file that could not be
written), 2 bad input (one line ``cdpm-nlp: error: FIELD: reason``, nothing written), 3 unreachable
target, 130 interrupted. Progress lines go to stderr (``--quiet`` silences them), results to stdout.
Cables are numbered from 1 everywhere a user reads or writes them. A reader that closes stdout
early (``| head``) changes neither the files nor the exit code: the results are complete, only the
rest of the printout is dropped (``shutdown``).
"""
from __future__ import annotations

if __name__ == "__main__":  # python -m cdpm_nlp.cli: own Ctrl-C and stdout before the heavy imports below
    from cdpm_nlp.shutdown import take_over

    take_over()

import argparse
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from cdpm_nlp.cli.args import (EXIT_FAILED, EXIT_INPUT, EXIT_INTERRUPT, EXIT_OK, EXIT_UNREACHABLE, build_parser, finite,
                       positive_int)
from cdpm_nlp.cli.common import (RUN_FILES, _announce_compiling, _body, _check_files, _check_out, _planar_only,
                         _print_cables, _retire_stale, _say, _slug, _write_files)
from cdpm_nlp.cli.path import _ik_targets, cmd_path
from cdpm_nlp.errors import CdpmError, ScenarioError, UsageError
from cdpm_nlp.io import to_json

__all__ = ["main", "build_parser", "EXIT_OK", "EXIT_FAILED", "EXIT_INPUT", "EXIT_UNREACHABLE", "EXIT_INTERRUPT"]


def cmd_validate(args) -> int:
    from cdpm_nlp.model.scenario import load_scenario

    sc = load_scenario(args.scenario)
    if _body(sc):
        from cdpm_nlp.cli import pose as cli_body

        return cli_body.validate(args, sc)
    extra = f", {len(sc.targets)} targets" if sc.targets else ""
    ws = f", workspace {sc.workspace.nx}x{sc.workspace.ny}" if sc.workspace else ""
    paths = f", {len(sc.paths)} path{'s' if len(sc.paths) != 1 else ''}" if sc.paths else ""
    n = sc.robot.n  # described as cli_body.validate describes the other kinds
    print(f"{args.scenario}: ok ({sc.name}: planar point mass, dimension 2, {n} cables, 2 DOF, redundancy {n - 2}"
          f"{extra}{ws}{paths})")
    return EXIT_OK


def cmd_dk(args) -> int:
    from cdpm_nlp.direct.paper import DirectSolver, lengths_from_trial
    from cdpm_nlp.model.scenario import load_scenario

    sc = load_scenario(args.scenario)
    if _body(sc):
        from cdpm_nlp.cli import pose as cli_body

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
    from cdpm_nlp.statics.plausible import cable_warnings, warn

    warnings = cable_warnings(robot, res.cables, sc.inverse.max_strain) if res.solved else []
    warn(warnings)
    if res.solved:
        from cdpm_nlp.plots import pose_label

        _write_files(args, robot, res.cables, res.arrays(), res.position,
                     f"{sc.name}: DK, end-effector at {pose_label(res.position)}")
    if args.json:
        hint = "an unstable equilibrium (a real end-effector leaves it)" if res.solved and not res.stable else None
        print(to_json({**res.to_dict(), "warnings": warnings, "hint": hint}))  # the fields of cli_body.dk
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
    from cdpm_nlp.inverse.scan import InverseSolver
    from cdpm_nlp.model.scenario import load_scenario
    from cdpm_nlp.compiled.status import IKStatus

    sc = load_scenario(args.scenario)
    if _body(sc):
        from cdpm_nlp.cli import pose as cli_body
        from cdpm_nlp.inverse.pose_nlp import check_fixed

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


def _grid(args, sc):
    from cdpm_nlp.model.robot import WorkspaceGrid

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
    from cdpm_nlp.reports.paper import TIMINGS, WORKSPACE_FILES, write_workspace_report
    from cdpm_nlp.model.scenario import load_scenario
    from cdpm_nlp.workspace.grid_sweep import sweep

    sc = load_scenario(args.scenario)
    if _body(sc):
        from cdpm_nlp.cli import pose as cli_body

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
    from cdpm_nlp import plots

    result = sweep(sc, grid, lambda_max=args.lambda_max, objective=args.objective, jobs=args.jobs,
                   executor=args.executor, scheduler=args.scheduler, progress=not args.quiet,
                   sag_cost=args.sag_cost, while_waiting=plots.preload)
    say(f"writing report to {out}/...")
    files = write_workspace_report(sc, result, out, result.jobs)  # written only once the sweep is complete
    _retire_stale(out, "workspace")  # e.g. the sag-error map of an earlier --sag-cost run
    if not args.quiet:
        print(result.summary_line())
        print(f"wrote {len(files)} files to {out}/")
    return EXIT_OK if result.counts.get("failed", 0) == 0 else EXIT_FAILED


def cmd_run(args) -> int:
    from cdpm_nlp.reports.paper import WORKSPACE_FILES
    from cdpm_nlp.reports.reproduce import run_scenario
    from cdpm_nlp.model.scenario import load_scenario

    sc = load_scenario(args.scenario)
    out = Path(args.out) if args.out else Path("results") / _slug(sc.name)
    if _body(sc):
        from cdpm_nlp.cli import pose as cli_body

        _announce_compiling(args)
        code = cli_body.run(args, sc, out, _check_out, _say(args))
        _retire_stale(out, "run")
        return code
    _check_out(out, (*RUN_FILES, *WORKSPACE_FILES))
    _announce_compiling(args)
    summary = run_scenario(sc, out, jobs=args.jobs, workspace=not args.no_workspace, progress=not args.quiet,
                           say=_say(args))
    _retire_stale(out, "run")  # e.g. the workspace files of an earlier run, after --no-workspace
    if not args.quiet:
        for line in summary.lines:
            print(line)
        print(f"wrote {len(summary.files)} files to {out}/")
    return EXIT_OK if summary.ok else EXIT_FAILED


def cmd_export(args) -> int:
    from cdpm_nlp.export.paper import DEFAULT_ITERATIONS, export_c, files_of
    from cdpm_nlp.model.scenario import load_scenario

    sc = load_scenario(args.scenario)
    body = _body(sc)
    if not body:
        if args.orientation is not None:
            raise UsageError("--orientation: a point-mass robot has no orientation")
        if args.start is not None and len(args.start) != 2:
            raise UsageError(f"--start: expected 2 coordinates X Y, got {len(args.start)}")
    else:
        from cdpm_nlp.export.pose import start_pose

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
    from cdpm_nlp.io import output_batch
    from cdpm_nlp.shutdown import MESSAGE, take_over
    from cdpm_nlp.compiled.status import ignore_late_interrupts, install_interrupt_handler

    program = argv is None  # the process is ours (not a call from Python code)
    if program:  # Ctrl-C: exit 130 at once, cleanly; a closed stdout does not stop the command
        take_over()
    install_interrupt_handler()  # a call from Python: KeyboardInterrupt (not in the CLI process)
    try:
        args = build_parser().parse_args(argv)
        with output_batch(then=ignore_late_interrupts if program else None):  # all of the files, or none
            return COMMANDS[args.command](args)
    except CdpmError as exc:
        msg = " ".join(str(exc).split())  # one line, whatever the message holds
        print(f"cdpm-nlp: error: {msg}", file=sys.stderr)
        return EXIT_FAILED if type(exc).__name__ == "OutputError" else EXIT_INPUT
    except KeyboardInterrupt:
        print(MESSAGE, file=sys.stderr)
        return EXIT_INTERRUPT
    except BrokenPipeError:
        return EXIT_OK
    finally:
        if program:
            ignore_late_interrupts()
            for stream in (sys.stdout, sys.stderr):  # a reader gone: nothing to print, no noise at exit
                if stream is not None:
                    stream.flush()
        jit = sys.modules.get("cdpm_nlp.compiled.jit")
        if jit is not None:  # the notice belongs to this command only (main can be called in-process)
            jit.on_first_compile(None)


if __name__ == "__main__":
    sys.exit(main())
