"""Command-line interface: ``cdpm-nlp validate | dk | ik | workspace | run``.

Exit codes: 0 success (solved / reached), 1 failed solve, 2 bad input, 3 unreachable target,
130 interrupted.
"""
from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from .errors import CdpmError, UsageError
from .io import to_json

EXIT_OK, EXIT_FAILED, EXIT_INPUT, EXIT_UNREACHABLE, EXIT_INTERRUPT = 0, 1, 2, 3, 130


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors, and negative numbers in any notation (-1e-3) read as values."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(r"^-(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?$|^-inf$")

    def error(self, message: str):  # type: ignore[override]
        raise UsageError(message)


def _float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if math.isnan(v):
        raise argparse.ArgumentTypeError(f"not a number: {text!r}")
    return v


def _finite(text: str) -> float:
    v = _float(text)
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite: {text!r}")
    return v


def _positive(text: str) -> float:
    v = _float(text)
    if not v > 0:
        raise argparse.ArgumentTypeError(f"must be > 0: {text!r}")
    return v


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1: {text!r}")
    return v


def _fix(text: str) -> tuple[int, float]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected I=LAMBDA, got {text!r}")
    i, lam = text.split("=", 1)
    try:
        idx = int(i)
    except ValueError:
        raise argparse.ArgumentTypeError(f"cable number must be an integer, got {i!r}") from None
    return idx, _positive(lam)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="cdpm-nlp", description="Exact positioning of planar CDPMs with sagging elastic cables.")
    p.add_argument("--version", action="version", version=f"cdpm-nlp {_version()}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    v = sub.add_parser("validate", help="check a scenario file")
    v.add_argument("scenario")

    d = sub.add_parser("dk", help="direct kinematics: where do given cable lengths put the end-effector?")
    d.add_argument("scenario")
    g = d.add_mutually_exclusive_group(required=True)
    g.add_argument("--lengths", nargs="+", type=_positive, metavar="L", help="unstretched lengths L0_i [m]")
    g.add_argument("--trial", nargs=2, type=_finite, metavar=("X", "Y"), help="trial point [m]: L0_i = lambda0 * chord")
    d.add_argument("--lambda0", type=_positive, default=None, help="aspect ratio for --trial (default: scenario, 1.01)")
    d.add_argument("--json", action="store_true", help="print one JSON object")

    k = sub.add_parser("ik", help="sag-bounded inverse kinematics: lengths and tensions that reach a target")
    k.add_argument("scenario")
    k.add_argument("--target", nargs=2, type=_finite, metavar=("X", "Y"), required=True)
    k.add_argument("--lambda-max", type=_positive, default=None, help="sag bound on L0_i/l_i (default: scenario, 1.1)")
    k.add_argument("--objective", choices=("sum", "max"), default=None)
    k.add_argument("--fix", nargs="+", type=_fix, default=None, metavar="I=LAMBDA",
                   help="prescribe cable I's aspect ratio (I from 1)")
    k.add_argument("--json", action="store_true")

    w = sub.add_parser("workspace", help="reachability report over a grid of targets")
    w.add_argument("scenario")
    w.add_argument("--out", default=None, help="output folder (default results/<scenario>/)")
    w.add_argument("--jobs", type=_positive_int, default=None, help="local processes (default: all cores)")
    w.add_argument("--lambda-max", type=_positive, default=None)
    w.add_argument("--objective", choices=("sum", "max"), default=None)
    w.add_argument("--grid", nargs=6, default=None, metavar=("X0", "X1", "NX", "Y0", "Y1", "NY"))
    w.add_argument("--executor", choices=("local", "dask"), default="local")
    w.add_argument("--scheduler", default=None, help="Dask scheduler address (with --executor dask)")
    w.add_argument("--quiet", action="store_true")

    r = sub.add_parser("run", help="run a scenario: paper reproduction, targets and workspace report")
    r.add_argument("scenario")
    r.add_argument("--out", default=None, help="output folder (default results/<scenario>/)")
    r.add_argument("--jobs", type=_positive_int, default=None)
    r.add_argument("--no-workspace", action="store_true", help="skip the workspace sweep")
    r.add_argument("--quiet", action="store_true")
    return p


def _version() -> str:
    from . import __version__

    return __version__


def _fmt(x: float, width: int = 10) -> str:
    return f"{x:{width}.6g}"


def _print_cables(cables) -> None:
    print(f"  {'cable':>5} {'H [N]':>11} {'V [N]':>11} {'L0 [m]':>11} {'L [m]':>11} "
          f"{'T_end [N]':>11} {'T_anc [N]':>11} {'Lambda':>9}")
    for i, c in enumerate(cables, 1):
        print(f"  {i:>5} {c.H:11.5g} {c.V:11.5g} {c.L0:11.6g} {c.length:11.6g} "
              f"{c.tension_end:11.5g} {c.tension_anchor:11.5g} {c.aspect_ratio:9.5f}")


def cmd_validate(args) -> int:
    from .scenario import load_scenario

    sc = load_scenario(args.scenario)
    extra = f", {len(sc.targets)} targets" if sc.targets else ""
    ws = f", workspace {sc.workspace.nx}x{sc.workspace.ny}" if sc.workspace else ""
    print(f"{args.scenario}: ok ({sc.name}: {sc.robot.n} cables{extra}{ws})")
    return EXIT_OK


def cmd_dk(args) -> int:
    from .direct import DirectSolver, lengths_from_trial
    from .scenario import load_scenario

    sc = load_scenario(args.scenario)
    robot = sc.robot
    if args.lengths is not None:
        if len(args.lengths) != robot.n:
            raise UsageError(f"--lengths: expected {robot.n} values (one per cable), got {len(args.lengths)}")
        L0, trial = np.array(args.lengths), None
    else:
        lam0 = sc.inverse.lambda0 if args.lambda0 is None else args.lambda0
        trial = tuple(args.trial)
        L0 = lengths_from_trial(robot, trial, lam0)
    res = DirectSolver(robot).solve(L0, trial=trial)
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


def cmd_ik(args) -> int:
    from .inverse import InverseSolver
    from .scenario import load_scenario
    from .status import IKStatus

    sc = load_scenario(args.scenario)
    fixed = None
    if args.fix is not None:
        seen = set()
        fixed = []
        for i, lam in args.fix:
            if not 1 <= i <= sc.robot.n:
                raise UsageError(f"--fix: cable number must be in 1..{sc.robot.n}, got {i}")
            if i in seen:
                raise UsageError(f"--fix: cable {i} given twice")
            seen.add(i)
            fixed.append((i - 1, lam))
    res = InverseSolver(sc.robot, sc.inverse).solve(tuple(args.target), lambda_max=args.lambda_max,
                                                     objective=args.objective, fixed=fixed)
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
        elif res.status is IKStatus.UNREACHABLE:
            req = (f"no Lambda_max reaches it ({res.reason})" if res.required_lambda is None
                   else f"the smallest Lambda_max that reaches it is {res.required_lambda:.6g}")
            print(f"{sc.name}: target ({tx:g}, {ty:g}) m UNREACHABLE with Lambda <= {res.lambda_max:g}: {req}")
        else:
            print(f"{sc.name}: target ({tx:g}, {ty:g}) m FAILED: {res.reason} (solver: "
                  f"{res.solver_status.value if res.solver_status else '-'})")
    return {IKStatus.REACHED: EXIT_OK, IKStatus.UNREACHABLE: EXIT_UNREACHABLE}.get(res.status, EXIT_FAILED)


def _grid(args, sc):
    from .robot import WorkspaceGrid

    if args.grid is None:
        if sc.workspace is None:
            raise UsageError("the scenario has no workspace block: give --grid X0 X1 NX Y0 Y1 NY")
        return sc.workspace
    names = ("X0", "X1", "NX", "Y0", "Y1", "NY")
    vals = []
    for name, text in zip(names, args.grid):
        try:
            vals.append(_positive_int(text) if name.startswith("N") else _finite(text))
        except argparse.ArgumentTypeError as exc:
            raise UsageError(f"--grid {name}: {exc}") from None
    return WorkspaceGrid(vals[0], vals[1], vals[2], vals[3], vals[4], vals[5])


def cmd_workspace(args) -> int:
    from .report import write_workspace_report
    from .scenario import load_scenario
    from .workspace import sweep

    sc = load_scenario(args.scenario)
    grid = _grid(args, sc)
    if args.executor == "dask" and not args.scheduler:
        raise UsageError("--executor dask needs --scheduler ADDRESS")
    if args.scheduler and args.executor != "dask":
        raise UsageError("--scheduler goes with --executor dask")
    out = Path(args.out) if args.out else Path("results") / sc.name.lower()
    result = sweep(sc, grid, lambda_max=args.lambda_max, objective=args.objective, jobs=args.jobs,
                   executor=args.executor, scheduler=args.scheduler, progress=not args.quiet)
    files = write_workspace_report(sc, result, out)  # written only once the sweep is complete
    if not args.quiet:
        print(result.summary_line())
        print(f"wrote {len(files)} files to {out}/")
    return EXIT_OK if result.counts.get("failed", 0) == 0 else EXIT_FAILED


def cmd_run(args) -> int:
    from .reproduce import run_scenario
    from .scenario import load_scenario

    sc = load_scenario(args.scenario)
    out = Path(args.out) if args.out else Path("results") / sc.name.lower()
    summary = run_scenario(sc, out, jobs=args.jobs, workspace=not args.no_workspace, progress=not args.quiet)
    if not args.quiet:
        for line in summary.lines:
            print(line)
        print(f"wrote {len(summary.files)} files to {out}/")
    return EXIT_OK if summary.ok else EXIT_FAILED


COMMANDS = {"validate": cmd_validate, "dk": cmd_dk, "ik": cmd_ik, "workspace": cmd_workspace, "run": cmd_run}


def main(argv: Sequence[str] | None = None) -> int:
    from .status import install_interrupt_handler

    install_interrupt_handler()
    try:
        args = build_parser().parse_args(argv)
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


if __name__ == "__main__":
    sys.exit(main())
