"""The command ``export`` for every robot kind: C code of the certified Newton step for a
controller (exit codes as in ``cli.main``)."""
from __future__ import annotations

from pathlib import Path

from cdpm_nlp.cli.args import EXIT_OK
from cdpm_nlp.cli.common import _announce_compiling, _check_out, _say


def cmd_export(args) -> int:
    from cdpm_nlp.export.build import DEFAULT_ITERATIONS, check_start, export_c, files_of
    from cdpm_nlp.model.scenario import load_scenario

    sc = load_scenario(args.scenario)
    r = sc.robot
    check_start(sc, args.start, args.orientation)  # bad input fails before any work
    out = Path(args.out)
    _check_out(out, files_of(sc.name))
    say = _say(args)
    _announce_compiling(args)
    say("solving the start target, generating C...")
    kw = dict(objective=args.objective, start=args.start, lambda_max=args.lambda_max,
              orientation=args.orientation,
              iterations=DEFAULT_ITERATIONS if args.iterations is None else args.iterations)
    ex, paths = export_c(sc, out, **kw)
    if not args.quiet:
        b = ex.baked
        where = ", ".join(f"{v:g}" for v in ex.start)
        print(f"{sc.name}: C export, objective {b.objective}, Lambda_max {b.lambda_max:g}, at most {ex.iterations} "
              f"Newton iterations per step, state from the solution at ({where})"
              + (" (position [m], angles [rad])" if r.rigid else " m"))
        print(f"wrote {len(paths)} files to {out}/: {', '.join(p.name for p in paths)}")
    return EXIT_OK
