"""Figures: every plot function writes a PNG, without a warning, for ordinary and for degenerate
input (no targets, a single row or column, a single point, no finite value, a grid of zero width,
empty arrays). Synthetic results only: no solver runs here."""
import subprocess
import sys
import warnings
from types import SimpleNamespace

import numpy as np
import pytest

from cdpm_nlp import WorkspaceGrid, plots
from cdpm_nlp.workspace.result import WorkspaceResult

from .conftest import HANG_GUARD_S

FIELDS = ("lam", "tension_end", "tension_anchor", "L0", "length")
QUANTITIES = ("tension_end", "tension_anchor", "length")


def _result(grid, n, status, values=None, boundary_segments=(), name="TEST", lambda_max=1.1):
    """A WorkspaceResult of the given status array (ny, nx); per-cable fields from ``values``
    (ny, nx) (the same for each cable, scaled by the cable number), NaN where not reached."""
    status = np.asarray(status, dtype=str)
    ny, nx = status.shape
    reached = status == "reached"
    if values is None:
        yy, xx = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
        values = 1.0 + 0.01 * (xx + 2 * yy)
    req = np.where(status != "unreachable", values, np.nan)
    arr = {k: np.where(reached[:, :, None], values[:, :, None] * np.arange(1, n + 1), np.nan) for k in FIELDS}
    # the result's arrays are indexed like the grid's axes, [ix, iy]
    res = WorkspaceResult(name, grid, lambda_max, "sum", status.T, req.T, point_time=np.zeros((nx, ny)),
                          boundary_tol=1e-6, area=float(reached.sum()) * 0.01,
                          **{k: np.swapaxes(v, 0, 1) for k, v in arr.items()})
    res.boundary_segments = list(boundary_segments)
    res.boundary = [p for s in boundary_segments for p in s]
    return res


def _all_figures(robot, res, out):
    paths = [plots.reachability_map(robot, res, out / "reach.png"),
             plots.required_lambda_map(robot, res, out / "required.png")]
    for q in QUANTITIES:
        paths.append(plots.cable_maps(robot, res, q, f"{q} [-]", out / f"{q}.png", f"{res.scenario}: {q}"))
    return paths


def _check_png(path):
    from PIL import Image

    assert path.is_file() and path.stat().st_size > 1000
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        w, h = im.size
    assert 200 < w < 3000 and 150 < h < 3000, (w, h)


def _no_warnings(fn, *args):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return fn(*args)


def _grid_cases():
    """(id, grid, status) for ordinary and degenerate grids."""
    mixed = np.array([["unreachable", "reached", "reached", "unreachable"],
                      ["unreachable", "reached", "reached", "reached"],
                      ["failed", "reached", "reached", "unreachable"]])
    return [
        ("mixed-4x3", WorkspaceGrid.planar(0.0, 2.0, 4, -2.0, -0.5, 3), mixed),
        ("single-column", WorkspaceGrid.planar(1.0, 1.0, 1, -2.0, -0.5, 5), np.array([["reached"]] * 5)),
        ("single-row", WorkspaceGrid.planar(0.2, 1.8, 6, -1.0, -1.0, 1), np.array([["reached"] * 6])),
        ("single-point", WorkspaceGrid.planar(1.0, 1.0, 1, -1.0, -1.0, 1), np.array([["reached"]])),
        ("nothing-reached", WorkspaceGrid.planar(0.0, 2.0, 3, -2.0, -0.5, 3), np.full((3, 3), "unreachable")),
        ("all-failed", WorkspaceGrid.planar(0.0, 2.0, 3, -2.0, -0.5, 2), np.full((2, 3), "failed")),
    ]


@pytest.mark.parametrize("case", _grid_cases(), ids=lambda c: c[0])
def test_workspace_figures_any_grid(csa, tmp_path, case):
    _, grid, status = case
    segs = [((0.05, -2.0), (0.06, -1.5)), ((0.06, -1.5), (0.05, -0.5))] if status.shape == (3, 4) else []
    res = _result(grid, csa.robot.n, status, boundary_segments=segs)
    for p in _no_warnings(_all_figures, csa.robot, res, tmp_path):
        _check_png(p)


def test_workspace_figures_all_nan_fields(csa, tmp_path):
    """Reached targets whose quantities are all NaN, and a required Lambda* that is NaN everywhere."""
    grid = WorkspaceGrid.planar(0.0, 2.0, 3, -2.0, -0.5, 3)
    res = _result(grid, csa.robot.n, np.full((3, 3), "reached"), values=np.full((3, 3), np.nan))
    for p in _no_warnings(_all_figures, csa.robot, res, tmp_path):
        _check_png(p)


def test_workspace_figures_constant_fields_and_odd_text(csa, tmp_path):
    """Every value equal (a colour scale of zero range), lambda_max infinite, '$' in the texts."""
    grid = WorkspaceGrid.planar(0.0, 2.0, 3, -2.0, -0.5, 3)
    res = _result(grid, csa.robot.n, np.full((3, 3), "reached"), values=np.full((3, 3), 1.05),
                  name="cost $5 and $x_i$", lambda_max=float("inf"))
    for p in _no_warnings(_all_figures, csa.robot, res, tmp_path):
        _check_png(p)


def test_workspace_figures_zero_width_and_empty_grids(csa, tmp_path):
    """Grids a WorkspaceGrid would refuse, as a caller might still pass them: three columns at the
    same x (zero width), and no grid points at all."""
    zero_width = SimpleNamespace(xs=np.full(3, 1.0), ys=np.linspace(-2.0, -0.5, 4))
    res = _result(zero_width, csa.robot.n, np.full((4, 3), "reached"))
    for p in _no_warnings(_all_figures, csa.robot, res, tmp_path / "zero"):
        _check_png(p)
    empty = SimpleNamespace(xs=np.empty(0), ys=np.empty(0))
    res = _result(empty, csa.robot.n, np.empty((0, 0), dtype=str))
    for p in _no_warnings(_all_figures, csa.robot, res, tmp_path / "empty"):
        _check_png(p)


def test_workspace_figures_four_cables(csb, tmp_path):
    res = _result(WorkspaceGrid.planar(0.0, 2.0, 5, -2.0, -0.5, 4), csb.robot.n, np.full((4, 5), "reached"))
    for p in _no_warnings(_all_figures, csb.robot, res, tmp_path):
        _check_png(p)


def _dk_solution(robot, target):
    from cdpm_nlp import DirectSolver, lengths_from_trial

    d = DirectSolver(robot).solve(lengths_from_trial(robot, target, 1.01), trial=target)
    assert d.solved
    return d.cables


def test_configuration_figure_without_targets(csa, tmp_path):
    """A scenario without targets: the anchors and a note (was a ZeroDivisionError)."""
    p = _no_warnings(plots.configuration_figure, csa.robot, [], tmp_path / "configurations.png", "CSA: none")
    _check_png(p)


@pytest.mark.parametrize("k", [1, 3])
def test_configuration_figure_cases(csa, tmp_path, k):
    sol = _dk_solution(csa.robot, (0.5, -1.2))
    cases = [{"label": "a", "target": (0.5, -1.2), "dk": sol, "ik": sol, "note": ""},
             {"label": "b", "target": (0.0, -0.2), "dk": sol, "ik": None, "note": "IK unreachable for every Λ_max"},
             {"label": "$c$", "target": (1.0, -2.0), "dk": None, "ik": None}][:k]
    p = _no_warnings(plots.configuration_figure, csa.robot, cases, tmp_path / "configurations.png", "CSA $test")
    _check_png(p)


def test_importing_plots_does_not_import_matplotlib():
    code = "import sys, cdpm_nlp.plots, cdpm_nlp.reports.workspace; sys.exit('matplotlib' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], timeout=HANG_GUARD_S).returncode == 0


def test_tick_labels():
    assert plots._tick_labels([0.0, 0.5, 1.0]) == ["0.0", "0.5", "1.0"]
    assert plots._tick_labels([-2.0, -1.0, 0.0]) == ["−2", "−1", "0"]
    assert plots._tick_labels([0.025, 0.05, 0.075]) == ["0.025", "0.050", "0.075"]
    assert plots._tick_labels([]) == []
    assert plots._tick_labels([1e6, 2e6]) == ["1e+06", "2e+06"]
