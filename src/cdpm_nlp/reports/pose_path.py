"""The `path` report of a body robot: ``reports.path``'s files, with the platform's orientation
columns (degrees) for a rigid platform, the dimension and platform in path.json, and the path drawn
over the robot in 3D (spatial) with a few configurations from their catenary profiles."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from cdpm_nlp.model.platform import path_degrees, wrapped_degrees
from cdpm_nlp.paths.pose import BodyPathRun
from cdpm_nlp.reports.path import _rows, columns, path_metadata, write_path_report

ANGLE_AXES = {2: (("theta", "deg"),), 3: (("roll", "deg"), ("pitch", "deg"), ("yaw", "deg"))}


def _angle_axes(robot) -> tuple:
    return ANGLE_AXES[robot.dim] if robot.rigid else ()


def body_path_csv(robot, run: BodyPathRun) -> str:
    """path.csv: t_s, the position, the platform's angles [deg] (rigid), then the planar columns."""
    axes = tuple(run.samples.axes) + _angle_axes(robot)
    view = run
    if robot.rigid:
        view = replace(run, position=np.hstack([run.position, path_degrees(run.angles)]))
    return _rows(view, axes, t=run.t, rate=run.rate, jump=run.branch_jump)


def body_targets_csv(robot, run) -> str:
    """targets.csv: the position, the platform's angles [deg] (rigid), then the planar columns (one
    row per target, as the planar point mass's targets.csv and path.csv without the time columns)."""
    axes = tuple(("xyz"[k], "m") for k in range(robot.dim)) + _angle_axes(robot)
    view = run
    if robot.rigid:
        deg = np.array([wrapped_degrees(a) if np.all(np.isfinite(a)) else [np.nan] * a.size for a in run.angles])
        view = replace(run, position=np.hstack([run.position, deg.reshape(run.angles.shape)]))
    return _rows(view, axes)


def body_path_metadata(sc, run: BodyPathRun) -> dict:
    r = sc.robot
    m = path_metadata(sc, run)
    m.update(dimension=r.dim, platform=r.platform,
             columns=columns(run.n, tuple(run.samples.axes) + _angle_axes(r), sag=run.sag_error is not None),
             orientation=None if not r.rigid else ("free: found by the solver (from equilibrium or "
                                                   "--free-orientation)" if run.free else "commanded"))
    m["settings"]["rates"] = "implicit function theorem on the certified optimum, `inverse.pose_rates.pose_rates`"
    return m


def _robot_figure(sc, run: BodyPathRun, path: Path, title: str) -> Path:
    from cdpm_nlp.plots import pose as bplots

    return bplots.path_figure(sc.robot, run.position, run.reached, run.shown or [], path,
                              f"{title}: the path over the robot, cables at {len(run.shown or [])} samples")


def write_body_path_report(sc, run: BodyPathRun, out: Path) -> list[Path]:
    return write_path_report(sc, run, out, csv=lambda r: body_path_csv(sc.robot, r), metadata=body_path_metadata,
                             robot_figure=_robot_figure)

