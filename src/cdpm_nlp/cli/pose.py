"""The commands ``validate``, ``dk`` and ``ik`` for spatial robots and rigid platforms
(``cli.py`` hands body scenarios over here; exit codes as there)."""
from __future__ import annotations

import math

import numpy as np

from cdpm_nlp.model.platform import angles_from_degrees, wrapped_degrees
from cdpm_nlp.model.platform_scenario import BodyScenario
from cdpm_nlp.cli.args import EXIT_FAILED, EXIT_OK, EXIT_UNREACHABLE
from cdpm_nlp.errors import UsageError
from cdpm_nlp.io import to_json
from cdpm_nlp.compiled.status import IKStatus

AXES = ("X", "Y", "Z")


def _kind(sc: BodyScenario) -> str:
    r = sc.robot
    return f"{'spatial' if r.dim == 3 else 'planar'} {'rigid platform' if r.rigid else 'point mass'}"


def _coords(values, robot, flag: str) -> np.ndarray:
    if len(values) != robot.dim:
        raise UsageError(f"{flag}: expected {robot.dim} coordinates ({' '.join(AXES[:robot.dim])}) for this "
                         f"{'spatial' if robot.dim == 3 else 'planar'} robot, got {len(values)}")
    return np.array(values, dtype=float)


def _write_files(args, robot, cables, position, title: str) -> None:
    """--csv (one row per cable, units in the header) and --plot of one solution."""
    from pathlib import Path

    from cdpm_nlp.io import write_text

    if args.csv is not None:
        ax = AXES[:robot.dim]
        head = ["cable"] + [f"anchor_{a.lower()}_m" for a in ax] + [f"attachment_{a.lower()}_m" for a in ax] + [
            "H_N", "V_N", "L0_m", "length_m", "tension_anchor_N", "tension_end_N", "lambda"] + [
            f"force_{a.lower()}_N" for a in ax]
        rows = [",".join(head)]
        for i, c in enumerate(cables, 1):
            vals = [*robot.anchors[i - 1], *c.attachment_world, c.H, c.V, c.L0, c.length, c.tension_anchor,
                    c.tension_end, c.aspect_ratio, *c.force_on_platform]
            rows.append(",".join([str(i)] + [repr(float(v)) for v in vals]))
        write_text(args.csv, "\n".join(rows) + "\n")
    if args.plot is not None:
        from cdpm_nlp.plots.pose import solution_figure

        solution_figure(robot, cables, position, Path(args.plot), title)


def validate(args, sc: BodyScenario) -> int:
    r = sc.robot
    extra = f", {len(sc.targets)} targets" if sc.targets else ""
    ws = f", workspace {'x'.join(str(n) for n in sc.workspace.shape)}" if sc.workspace else ""
    how = "orientation from equilibrium" if r.orientation_from_equilibrium else f"redundancy {r.redundancy}"
    paths = f", {len(sc.paths)} path{'s' if len(sc.paths) != 1 else ''}" if sc.paths else ""  # as the planar line
    print(f"{args.scenario}: ok ({sc.name}: {_kind(sc)}, dimension {r.dim}, {r.n} cables, {r.dof} DOF, "
          f"{how}{extra}{ws}{paths})")
    return EXIT_OK


def _pose_line(robot, position, angles) -> str:
    pos = ", ".join(f"{a.lower()} = {v:.9g}" for a, v in zip(AXES, position))
    if not robot.rigid:
        return f"{pos} m"
    names = ("theta",) if robot.dim == 2 else ("roll", "pitch", "yaw")
    ang = ", ".join(f"{n} = {a:.9g}" for n, a in zip(names, wrapped_degrees(angles)))
    return f"{pos} m, {ang} deg"


def _pose_title(robot, position, angles) -> str:
    """A figure title's pose: ``_pose_line`` rounded to 1e-6 m and deg (``plots.pose_label``)."""
    from cdpm_nlp.plots import pose_label

    return pose_label(position, [math.degrees(a) for a in angles] if robot.rigid else None)


def _print_cables(cables, spatial: bool) -> None:
    from cdpm_nlp.cli.common import _print_cables as table

    table(cables, "|h| [N]" if spatial else "H [N]")


def _verification(v) -> str:
    return (f"  verification: max position error {v.max_position_error:.2e} m, equilibrium error "
            f"{v.equilibrium_error:.2e} (of the weight), moment error {v.moment_error:.2e}")


def start_hint(robot) -> str:
    """What an unstable DK answer tells the user: another equilibrium may be the one expected."""
    names = " ".join(AXES[:robot.dim]) + ("" if not robot.rigid else " THETA" if robot.dim == 2 else
                                          " ROLL PITCH YAW")
    return (f"an unstable equilibrium (a real platform leaves it); the lengths may have others: give --start "
            f"{names} near the pose you expect")


def dk(args, sc: BodyScenario) -> int:
    from cdpm_nlp.direct.pose import BodyDirect
    from cdpm_nlp.cli.common import _check_files

    _check_files(args)
    r = sc.robot
    start = None
    if args.start is not None:
        if not r.rigid:
            if len(args.start) != r.dim:
                raise UsageError(f"--start: expected {r.dim} coordinates for this point-mass robot, got {len(args.start)}")
        elif len(args.start) != r.dof:
            raise UsageError(f"--start: expected {r.dof} values (the position [m], then {r.n_angles} "
                             f"angle{'s' if r.n_angles > 1 else ''} [deg]), got {len(args.start)}")
        start = (np.array(args.start[:r.dim]), np.radians(args.start[r.dim:]))
    if args.lengths is not None:
        if args.orientation is not None:
            raise UsageError("--orientation: goes with --trial (use --start for the solver's start pose)")
        if len(args.lengths) != r.n:
            raise UsageError(f"--lengths: expected {r.n} values (one per cable), got {len(args.lengths)}")
        L0 = np.array(args.lengths)
    else:
        pos = _coords(args.trial, r, "--trial")
        ang = angles_from_degrees(args.orientation, r)
        lam0 = sc.inverse.lambda0 if args.lambda0 is None else args.lambda0
        L0 = lam0 * np.linalg.norm(r.attachment_world(pos, ang) - r.anchors, axis=1)
        if np.any(L0 <= 0):
            raise UsageError("--trial: an attachment point lies on its anchor")
        start = start or (pos, ang)
    res = BodyDirect(r).solve(L0, start=start)
    from cdpm_nlp.statics.plausible import cable_warnings, warn

    warnings = cable_warnings(r, res.cables, sc.inverse.max_strain) if res.solved else []
    warn(warnings)
    hint = start_hint(r) if res.solved and not res.stable else None
    if res.solved:
        _write_files(args, r, res.cables, res.position, f"{sc.name}: DK, {_pose_title(r, res.position, res.angles)}")
    if args.json:
        print(to_json({**res.to_dict(), "warnings": warnings, "hint": hint}))
        return EXIT_OK if res.solved else EXIT_FAILED
    if res.solved:
        eig = ", ".join(f"{e:.4g}" for e in res.stiffness_eigenvalues)
        how = "stable," if res.stable else f"NOT stable: {hint};"
        print(f"{sc.name}: solved, platform at {_pose_line(r, res.position, res.angles)} "
              f"({how} stiffness eigenvalues {eig})")
        _print_cables(res.cables, r.dim == 3)
    else:
        print(f"{sc.name}: FAILED ({res.message})")
    print(_verification(res.verification))
    return EXIT_OK if res.solved else EXIT_FAILED


def orientation_columns(path, robot) -> tuple[str, ...]:
    """The orientation columns [deg] a CSV file of poses gives: theta_deg, or roll_deg, pitch_deg,
    yaw_deg, when its header names one of them (rigid platforms whose orientation does not follow
    from equilibrium only; a usage error for those whose does, unless the file is the tool's own
    output, with a status column: its angles are then the solver's, skipped); else none."""
    import csv
    from pathlib import Path

    angles = ("theta_deg",) if robot.dim == 2 else ("roll_deg", "pitch_deg", "yaw_deg")
    try:
        with open(Path(path), newline="", encoding="utf-8") as f:
            head = {c.strip() for c in next(csv.reader(f), [])}
    except (OSError, UnicodeDecodeError, csv.Error):
        head = set()  # read_table reports the problem with the file
    if not (robot.rigid and head & set(angles)):
        return ()
    if robot.orientation_from_equilibrium:
        if "status" in head:
            return ()
        raise UsageError(f"{path}: the orientation of this robot follows from equilibrium; give positions only")
    return angles


def pose_columns(robot) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(optional, skipped) orientation columns of a CSV file of poses (``paths.read_table``): the
    angles a rigid platform may be given, or those of the solver's output where its orientation
    follows from equilibrium."""
    if not robot.rigid:
        return (), ()
    angles = ("theta_deg",) if robot.dim == 2 else ("roll_deg", "pitch_deg", "yaw_deg")
    return ((), angles) if robot.orientation_from_equilibrium else (angles, ())


def _targets_file(path, robot) -> list[tuple[np.ndarray, np.ndarray | None]]:
    """--targets FILE.csv: a header naming x, y (, z) [m] and, for a rigid platform whose
    orientation does not follow from equilibrium, optionally theta_deg or roll_deg, pitch_deg,
    yaw_deg; one target per row."""
    from cdpm_nlp.model.paths import read_table

    names = tuple("xyz"[:robot.dim])
    angles = orientation_columns(path, robot)
    optional, skip = pose_columns(robot)
    table = read_table(path, names + angles, "target", () if angles else optional, skip)[0]
    with_angles = bool(angles)
    return [(row[:robot.dim], np.radians(row[robot.dim:]) if with_angles else None) for row in table]


def _ik_targets(args, sc: BodyScenario, fixed) -> int:
    from pathlib import Path

    from cdpm_nlp.inverse.pose import BodyInverse
    from cdpm_nlp.reports.pose import targets_csv
    from cdpm_nlp.cli.common import _check_out, _say
    from cdpm_nlp.io import write_text

    for flag in ("plot", "csv", "orientation"):
        if getattr(args, flag, None) is not None:
            raise UsageError(f"--{flag}: goes with --target, not --targets")
    if args.json:
        raise UsageError("--json: not with --targets (its output is CSV rows per target)")
    if args.out is not None:
        _check_out(Path(args.out), ("targets.csv",))
    targets = _targets_file(args.targets, sc.robot)
    say = _say(args)
    say(f"solving {len(targets)} targets...")
    solver = BodyInverse(sc.robot, sc.inverse)
    free = bool(args.free_orientation)
    bound = None if args.orientation_bound is None else math.radians(args.orientation_bound)
    results = [solver.solve(p, a, lambda_max=args.lambda_max, objective=args.objective, fixed=fixed,
                            free_orientation=free, orientation_bound=bound) for p, a in targets]
    costs = None
    if not args.no_sag_cost:  # what ignoring sag costs, per target (warm-started from the previous one)
        from cdpm_nlp.straight.pose import BodySagCostSolver

        sag = BodySagCostSolver(sc.robot, sc.inverse, free_orientation=free, orientation_bound=bound)
        costs, warm = [], None
        for p, a in targets:
            c, warm = sag.at(p, a, warm)
            costs.append(c)
        from cdpm_nlp.paths.follow import sag_gaps

        for g in sag_gaps([r.reached for r in results], [c.error for c in costs], [c.reason for c in costs]):
            say(f"sag_error_m empty at {g['samples']} reached targets (the first in row {g['first_sample'] + 1}): "
                f"{g['reason']}")
    text = targets_csv(sc, results, costs)
    counts = {s: sum(r.status is s for r in results) for s in IKStatus}
    line = (f"{len(targets)} targets: {counts[IKStatus.REACHED]} reached, {counts[IKStatus.UNREACHABLE]} "
            f"unreachable, {counts[IKStatus.FAILED]} failed")  # the planar summary (cli_path._ik_targets)
    if args.out is not None:
        out = Path(args.out) / "targets.csv"
        write_text(out, text)
        if not args.quiet:
            print(f"{sc.name}: {line}; wrote {out}")
    else:
        print(text, end="")
        say(line)
    if counts[IKStatus.FAILED]:
        return EXIT_FAILED
    return EXIT_UNREACHABLE if counts[IKStatus.UNREACHABLE] else EXIT_OK


def ik(args, sc: BodyScenario, fixed) -> int:
    from cdpm_nlp.inverse.pose import BodyInverse
    from cdpm_nlp.cli.common import _check_files

    if args.targets is not None:
        return _ik_targets(args, sc, fixed)
    if args.out is not None or args.no_sag_cost:
        raise UsageError(f"{'--out' if args.out is not None else '--no-sag-cost'}: goes with --targets FILE.csv")
    _check_files(args)
    r = sc.robot
    target = _coords(args.target, r, "--target")
    free = bool(args.free_orientation)
    if free and not r.rigid:
        raise UsageError("--free-orientation: a point-mass end-effector has no orientation")
    if args.orientation_bound is not None and not (free or r.orientation_from_equilibrium):
        raise UsageError("--orientation-bound: goes with --free-orientation")
    if free and args.orientation is not None:
        raise UsageError("--orientation: the orientation is free (--free-orientation); give one or the other")
    angles = angles_from_degrees(args.orientation, r) if args.orientation is not None else None
    bound = None if args.orientation_bound is None else math.radians(args.orientation_bound)
    res = BodyInverse(r, sc.inverse).solve(target, angles, lambda_max=args.lambda_max, objective=args.objective,
                                           fixed=fixed, free_orientation=free, orientation_bound=bound)
    if res.reached:
        _write_files(args, r, res.cables, res.position,
                     f"{sc.name}: IK at {_pose_title(r, res.position, res.angles)}, objective {res.objective}")
    if args.json:
        print(to_json(res.to_dict()))
    else:
        shown = res.angles if res.reached else (angles if angles is not None else np.zeros(r.n_angles))
        where = _pose_line(r, target, shown)
        if res.free_orientation and not res.reached:
            where = ", ".join(f"{a.lower()} = {v:.9g}" for a, v in zip(AXES, target)) + " m (orientation free)"
        if res.reached:
            print(f"{sc.name}: target {where} reached with Lambda <= {res.lambda_max:g} (objective {res.objective})")
            _print_cables(res.cables, r.dim == 3)
            print(_verification(res.verification))
            for a in res.active:
                print(f"  active bound: {a}")
            if res.cap_note():
                print(f"  note: {res.cap_note()}")
            if not res.optimal:
                print("  note: every equation and bound holds (verified); the point comes from the min-max "
                      "Lambda solve, not from an optimum of this objective")
        elif res.status is IKStatus.UNREACHABLE and res.required_lambda is None:
            print(f"{sc.name}: target {where} UNREACHABLE: {res.reason}")
        elif res.status is IKStatus.UNREACHABLE:
            print(f"{sc.name}: target {where} UNREACHABLE with Lambda <= {res.lambda_max:g}: the smallest "
                  f"Lambda_max found to reach it is {res.required_lambda:.6g} ({res.proof})")
        else:
            print(f"{sc.name}: target {where} FAILED: {res.reason}")
    return {IKStatus.REACHED: EXIT_OK, IKStatus.UNREACHABLE: EXIT_UNREACHABLE}.get(res.status, EXIT_FAILED)


def _grid(args, sc: BodyScenario):
    """--grid (6 values planar, 9 spatial) and --orientation, validated as a workspace block."""
    from cdpm_nlp.model.platform_scenario import _grid as grid_block
    from cdpm_nlp.errors import ScenarioError

    r = sc.robot
    if args.grid is None and args.orientation is None:
        if sc.workspace is None:
            raise UsageError("the scenario has no workspace block: give --grid")
        return sc.workspace
    block: dict = {}
    if args.grid is None:
        if sc.workspace is None:
            raise UsageError("the scenario has no workspace block: give --grid")
        block = {a: list(ax) for a, ax in zip("xyz", sc.workspace.axes)}
    else:
        want = 3 * r.dim
        if len(args.grid) != want:
            names = "X0 X1 NX Y0 Y1 NY" + (" Z0 Z1 NZ" if r.dim == 3 else "")
            raise UsageError(f"--grid: expected {want} values {names} for this "
                             f"{'spatial' if r.dim == 3 else 'planar'} robot, got {len(args.grid)}")
        for k, axis in enumerate("xyz"[:r.dim]):
            vals = []
            for j, text in enumerate(args.grid[3 * k:3 * k + 3]):
                try:
                    vals.append(int(text) if j == 2 else float(text))
                except ValueError:
                    kind = "an integer count" if j == 2 else "a number"
                    raise UsageError(f"--grid: {axis} must be [start, stop, count]; {text!r} is not {kind}") from None
            block[axis] = vals
    ori = args.orientation if args.orientation is not None else (
        None if sc.workspace is None else sc.workspace.orientation)
    if ori is not None:
        block["orientation"] = list(ori)
    try:
        return grid_block(block, r)
    except ScenarioError as exc:
        raise UsageError(f"--grid: {exc}") from None


def workspace(args, sc: BodyScenario, slug: str, check_out, say) -> int:
    from pathlib import Path

    from cdpm_nlp.reports.pose import WORKSPACE_FILES, workspace_markdown, write_workspace_files
    from cdpm_nlp.workspace.pose_sweep import sweep
    from cdpm_nlp.cli.common import _retire_stale
    from cdpm_nlp.io import write_text
    from cdpm_nlp.reports.paper import TIMINGS, write_timings

    if args.executor != "local" or args.scheduler:
        raise UsageError("--executor/--scheduler: not supported for spatial or rigid-platform robots yet")
    grid = _grid(args, sc)
    out = Path(args.out) if args.out else Path("results") / f"{slug}-workspace"
    check_out(out, (*WORKSPACE_FILES, "report.md", TIMINGS))
    if (out / "run.json").exists():
        raise UsageError(f"--out: {out} holds a reproduction written by `cdpm-nlp run` (run.json); the workspace "
                         "report would replace its report.md: choose another folder")
    say(f"workspace sweep: {'x'.join(str(n) for n in grid.shape)} targets...")
    res = sweep(sc, grid, lambda_max=args.lambda_max, objective=args.objective, jobs=args.jobs,
                sag_cost=args.sag_cost)
    files = write_workspace_files(sc, res, out)
    files.append(write_text(out / "report.md", f"# {sc.name}: workspace\n\n" + workspace_markdown(sc, res)))
    files.append(write_timings(out, {"wall_s": res.wall_time, "jobs": res.jobs}))
    _retire_stale(out, "workspace")  # e.g. the sag-error figure of an earlier --sag-cost run
    if not args.quiet:
        print(res.summary_line())
        print(f"wrote {len(files)} files to {out}/")
    return EXIT_OK if res.counts["failed"] == 0 else EXIT_FAILED


def run(args, sc: BodyScenario, out, check_out, say) -> int:
    from cdpm_nlp.reports.pose import RUN_FILES, WORKSPACE_FILES, run_body_scenario

    check_out(out, (*RUN_FILES, *WORKSPACE_FILES))
    lines, ok = run_body_scenario(sc, out, jobs=args.jobs, workspace=not args.no_workspace, say=say)
    if not args.quiet:
        for line in lines:
            print(line)
    return EXIT_OK if ok else EXIT_FAILED

