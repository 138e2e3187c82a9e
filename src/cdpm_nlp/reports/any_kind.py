"""The reports of every robot kind behind one interface: the commands call these, and each picks the
kind's writer (the workspace of every kind, ``workspace``; ``run``: the planar point mass's paper
reproduction, ``reproduce``, the others' targets report, ``run``). The paths and targets of every
kind have one writer each, in ``reports.path``."""
from __future__ import annotations

from pathlib import Path


def _planar(sc) -> bool:
    return sc.robot.planar_point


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
    from cdpm_nlp.reports.workspace import workspace_files as ws

    if _planar(sc):
        from cdpm_nlp.reports.reproduce import RUN_FILES
    else:
        from cdpm_nlp.reports.run import RUN_FILES
    return (*RUN_FILES, *ws(sc))


def run_scenario(sc, out: Path, *, jobs: int | None, workspace: bool, progress: bool, say) -> tuple[list[str], bool]:
    """The scenario's whole report (targets, tables, figures, workspace): (summary lines, no failure)."""
    if _planar(sc):
        from cdpm_nlp.reports.reproduce import run_scenario as planar

        s = planar(sc, out, jobs=jobs, workspace=workspace, progress=progress, say=say)
        return [*s.lines, f"wrote {len(s.files)} files to {out}/"], s.ok
    from cdpm_nlp.reports.run import run_body_scenario

    return run_body_scenario(sc, out, jobs=jobs, workspace=workspace, say=say)
