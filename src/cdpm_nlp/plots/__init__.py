"""Figures (the only package that imports matplotlib), one function per figure for every robot
kind (planar or spatial, point mass or rigid platform):

- ``plots.robot``: the robot itself: one solution with its tensions (``solution_figure``), the
  configurations of a scenario's targets, DK vs IK (``configuration_figure``, paper Figs. 2/4),
  a path over the robot (``path_robot_figure``); cable profiles and platform outlines;
- ``plots.workspace``: maps of a workspace sweep (``reachability_map``, ``required_lambda_map``,
  ``sag_error_map``, ``cable_maps``; paper Figs. 3/5/6): a planar grid in one panel, a spatial
  grid in z-slices;
- ``plots.series``: a path's lengths, rates, tensions and aspect ratios over time;
- ``plots.calibration``: a calibration's residuals.

Made to be quick (every workspace report writes six figures): matplotlib is imported on the first
figure (or with :func:`preload`); each figure is a ``matplotlib.figure.Figure`` on its own Agg
canvas laid out at fixed positions in inches (``plots._layout``), drawn once; the maps draw their
ticks, labels and colour scales as plain figure text. Every function accepts empty input (no
targets, a single row or column, no finite value) and then draws what exists with a note.
"""
from __future__ import annotations

from cdpm_nlp.plots._layout import _CAPTURE, _tick_labels, pose_label, pose_number, preload  # noqa: F401 (_tick_labels: tests)
from cdpm_nlp.plots.robot import configuration_figure, path_robot_figure, solution_figure
from cdpm_nlp.plots.series import path_lambda_figure, path_lengths_figure, path_rates_figure, path_tensions_figure
from cdpm_nlp.plots.workspace import cable_maps, reachability_map, required_lambda_map, sag_error_map


def render(name: str, *args) -> bytes:
    """The PNG bytes of the figure function ``name`` of this module called with ``args`` (its
    path argument is not written): for drawing figures in worker processes (``reports.workspace``)."""
    _CAPTURE.on, _CAPTURE.png = True, b""
    try:
        globals()[name](*args)
        return _CAPTURE.png
    finally:
        _CAPTURE.on = False


__all__ = ["cable_maps", "configuration_figure", "path_lambda_figure", "path_lengths_figure", "path_rates_figure",
           "path_robot_figure", "path_tensions_figure", "pose_label", "pose_number", "preload", "reachability_map",
           "render", "required_lambda_map", "sag_error_map", "solution_figure"]
