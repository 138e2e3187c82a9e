"""Helpers shared by the command modules: progress lines, output-folder checks, stale files, exit
codes."""
from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Callable

from cdpm_nlp.cli.args import EXIT_FAILED, EXIT_OK, EXIT_UNREACHABLE
from cdpm_nlp.errors import UsageError
from cdpm_nlp.io import folder_problem


def _say(args) -> Callable[[str], None]:
    """A progress line on stderr, unless --quiet."""
    if getattr(args, "quiet", False):
        return lambda _msg: None

    def say(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    return say


def _announce_compiling(args) -> None:
    """Print a line before the first C compilation of the solver functions (a cold cache)."""
    from cdpm_nlp.compiled import jit

    say = _say(args)
    jit.on_first_compile(lambda: say("compiling solver functions (first use, ~10 s; cached for later runs)..."))


def _slug(name: str) -> str:
    """A scenario name as a folder name (no separators, no '..')."""
    return re.sub(r"[^a-z0-9._-]+", "-", name.lower()).strip("-.") or "scenario"


def _check_out(out: Path, names) -> None:
    why = folder_problem(out, names)
    if why is not None:
        raise UsageError(f"--out: {why}")


def _retire_stale(out: Path, command: str) -> None:
    """Files of ``command``'s own report (for any kind of robot) that this run does not write are
    results of an earlier run: removed when the output batch commits (``io.retire``)."""
    from cdpm_nlp.io import retire
    from cdpm_nlp.reports import path as path_report
    from cdpm_nlp.reports import run as run_report
    from cdpm_nlp.reports.reproduce import REFERENCE_FILES
    from cdpm_nlp.reports.timings import TIMINGS
    from cdpm_nlp.reports.workspace import BOUNDARY, MAPS, RETIRED

    ws = ("workspace.csv", BOUNDARY, "workspace.json", *MAPS.values(), *RETIRED)
    names = {"workspace": (*ws, "report.md", TIMINGS),
             "run": (*run_report.RUN_FILES, *REFERENCE_FILES, *ws),
             "path": (*path_report.PATH_FILES, TIMINGS)}[command]
    retire(out, dict.fromkeys(names))


def _check_files(args) -> None:
    """--plot / --csv: the files must be writable, checked before solving (exit 2, nothing written)."""
    from cdpm_nlp.io import folder_problem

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


def _exit_of(counts: dict) -> int:
    """0 every target or sample reached, 3 some unreachable (none failed), 1 some failed."""
    from cdpm_nlp.paths.run import exit_status

    return {"reached": EXIT_OK, "unreachable": EXIT_UNREACHABLE}.get(exit_status(counts), EXIT_FAILED)
