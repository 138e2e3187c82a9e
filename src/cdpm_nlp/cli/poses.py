"""Poses read from CSV files (``ik --targets``, ``path`` with a CSV file): the position columns and,
for a rigid platform, its orientation columns [deg], checked against the robot."""
from __future__ import annotations

import numpy as np

from cdpm_nlp.errors import UsageError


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
    """(optional, skipped) orientation columns of a CSV file of poses (``model.paths.read_table``): the
    angles a rigid platform may be given, or those of the solver's output where its orientation
    follows from equilibrium."""
    if not robot.rigid:
        return (), ()
    angles = ("theta_deg",) if robot.dim == 2 else ("roll_deg", "pitch_deg", "yaw_deg")
    return ((), angles) if robot.orientation_from_equilibrium else (angles, ())


def path_csv(path, robot) -> tuple:
    """A CSV path of a body robot: t [s], the position [m] and, for a rigid platform whose
    orientation does not follow from equilibrium, optionally its angles [deg]; (samples, angles
    [rad] or None)."""
    from cdpm_nlp.model.paths import PLANAR_AXES, SPATIAL_AXES, PathSamples, read_table, velocities

    axes = SPATIAL_AXES if robot.dim == 3 else PLANAR_AXES
    names = orientation_columns(path, robot)
    with_angles = bool(names)
    cols = ("t", *(a for a, _ in axes), *names)
    optional, skip = pose_columns(robot)
    data, rows = read_table(path, cols, "sample", () if names else optional, skip)
    t = data[:, 0]
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        raise UsageError(f"{path}: row {rows[k]}, column t: times must increase (t = {t[k]:g} s after {t[k - 1]:g} s)")
    pos = data[:, 1:1 + robot.dim]
    samples = PathSamples(t, pos, velocities(t, pos), None, axes, velocity_exact=False)
    return samples, (np.radians(data[:, 1 + robot.dim:]) if with_angles else None)


def read_targets(path, robot) -> list[tuple[np.ndarray, np.ndarray | None]]:
    """--targets FILE.csv: a header naming x, y (, z) [m] and, for a rigid platform whose
    orientation does not follow from equilibrium, optionally theta_deg or roll_deg, pitch_deg,
    yaw_deg; one target per row."""
    from cdpm_nlp.model.paths import read_table

    names = tuple("xyz"[:robot.dim])
    angles = orientation_columns(path, robot)
    optional, skip = pose_columns(robot)
    table = read_table(path, names + angles, "target", () if angles else optional, skip)[0]
    return [(row[:robot.dim], np.radians(row[robot.dim:]) if angles else None) for row in table]
