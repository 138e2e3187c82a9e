"""The reports of every robot kind behind one interface, called by the commands: the workspace
(``reports.workspace``) and ``run`` (``reports.run``, with the paper's reproduction where there are
published values). The paths and targets of every kind have one writer each, in ``reports.path``."""
from __future__ import annotations

from pathlib import Path


def workspace_files(sc) -> tuple[str, ...]:
    """The files a workspace report writes (its folder is checked for them before any solve)."""
    from cdpm_nlp.reports import workspace
    from cdpm_nlp.reports.timings import TIMINGS

    return (*workspace.workspace_files(sc), "report.md", TIMINGS)


def write_workspace_report(sc, res, out: Path) -> list[Path]:
    """Every file of the workspace report of a finished sweep ``res``."""
    from cdpm_nlp.reports.workspace import write_workspace_report as write

    return write(sc, res, out, res.jobs)


def run_files(sc) -> tuple[str, ...]:
    """The files ``run`` writes."""
    from cdpm_nlp.reports.run import run_files as own
    from cdpm_nlp.reports.workspace import workspace_files as ws

    return (*own(sc), *ws(sc))


def run_scenario(sc, out: Path, *, jobs: int | None, workspace: bool, progress: bool, say) -> tuple[list[str], bool]:
    """The scenario's whole report (targets, tables, figures, workspace): (summary lines, no failure)."""
    from cdpm_nlp.reports.run import run_scenario as run

    return run(sc, out, jobs=jobs, workspace=workspace, progress=progress, say=say)
