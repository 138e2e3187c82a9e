"""What the figures say, checked on their matplotlib objects (not pixels): rounded pose numbers in
titles, legends and axis labels present and visible, colour scales ticked where the data are,
y ranges that show the curves, tension labels that name their ends and sit off the cables."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cdpm_nlp import plots
from cdpm_nlp.model.scenario_types import WorkspaceGrid
from cdpm_nlp.workspace.result import WorkspaceResult
from cdpm_nlp.plots import _layout
from cdpm_nlp.model.scenario import load_scenario

from .conftest import cli


@pytest.fixture
def pages(monkeypatch):
    """The figures drawn instead of their files."""
    figs = []
    monkeypatch.setattr(_layout._Page, "save", lambda self, path: figs.append(self.fig) or path)
    return figs


def _number(text: str) -> float | None:
    try:
        return float(text.replace("−", "-"))
    except ValueError:
        return None


def test_pose_numbers_are_rounded_to_a_micrometre():
    assert plots.pose_number(0.00210695884) == "0.002107"
    assert plots.pose_number(5.00564024e-13) == plots.pose_number(-1.22872016e-14) == "0"
    assert plots.pose_number(-2.5) == "-2.5" and plots.pose_number(1234.5678912) == "1234.567891"
    assert plots.pose_label([5.00564024e-13, 0.00210695884], [1.22872016e-14]) == \
        "x = 0, y = 0.002107 m, theta = 0 deg"
    assert plots.pose_label([1.0, 2.0, 3.0], [0.0, 0.0, 10.000000001]) == \
        "x = 1, y = 2, z = 3 m, roll = 0, pitch = 0, yaw = 10 deg"


def test_ik_plot_title_has_no_solver_digits(tmp_path, capsys, monkeypatch):
    """A rigid platform on its symmetry axis: theta comes out as ~1e-15 deg and x as 2 +- 1e-16."""
    titles = []
    monkeypatch.setattr(plots, "solution_figure", lambda robot, cables, pos, path, title: titles.append(title))
    code, _, _ = cli(["ik", "scenarios/planar_rigid4.yaml", "--target", "2", "1.5", "--free-orientation", "--plot",
                      tmp_path / "p.png"], capsys)
    assert code == 0 and titles == ["planar-rigid4: IK at x = 2, y = 1.5 m, theta = 0 deg, objective sum"]


def _body_result(grid: WorkspaceGrid, n: int, sag_mm=None) -> WorkspaceResult:
    shape = grid.shape
    status = np.full(shape, "reached", dtype="<U11")
    status.flat[0], status.flat[-1] = "unreachable", "failed"
    req = np.linspace(0.9993, 0.9999, status.size).reshape(shape)
    nan = np.full((*shape, n), np.nan)
    sag = None if sag_mm is None else 1e-3 * np.geomspace(*sag_mm, status.size).reshape(shape)
    return WorkspaceResult("test", grid, 1.1, "sum", status, req, nan, nan.copy(), nan.copy(), nan.copy(), nan.copy(),
                           sag_error=sag)


SPATIAL = WorkspaceGrid(((-4.5, 4.5, 4), (-3.0, 3.0, 3), (1.0, 3.0, 3)), (0.0, 0.0, 0.0))


def test_spatial_reachability_slices_have_a_legend_of_the_verdicts(pages, tmp_path):
    robot = load_scenario("scenarios/cogiro8.yaml").robot
    plots.reachability_map(robot, _body_result(SPATIAL, robot.n), tmp_path / "s.png")
    labels = [t.get_text() for lg in pages[-1].legends for t in lg.get_texts()]
    assert any(s.startswith("reached") for s in labels) and any(s.startswith("needs Λₘₐₓ > 1.1") for s in labels)
    assert any(s.startswith("solver failed (1)") for s in labels)
    titles = [t.get_text() for t in pages[-1].texts]
    assert {"z = 1 m", "z = 2 m", "z = 3 m"} <= set(titles)  # one panel per z-slice


def test_spatial_sag_error_scale_is_ticked_near_the_smallest_error(pages, tmp_path):
    """Errors from 0.02 to 5 mm: the lowest tick within a factor 2.5 of the least error (a linear
    scale ticked 1, 2, 3, 4, 5 mm left the lower fifth unmarked)."""
    robot = load_scenario("scenarios/cogiro8.yaml").robot
    plots.sag_error_map(robot, _body_result(SPATIAL, robot.n, sag_mm=(0.02, 5.0)), tmp_path / "e.png")
    # the colour scale's tick labels [m] (the axes' are 0 or at least 0.5 m, the anchors' numbers 1..8)
    values = [v for v in (_number(t.get_text()) for t in pages[-1].texts) if v is not None and 0 < v < 0.01]
    assert min(values) <= 2.5 * 0.02e-3 and max(values) >= 5.0e-3 / 2.5


def test_planar_sag_error_scale_has_ticks_below_a_centimetre(csb, pages, tmp_path):
    """CSB's errors run from 2e-5 to 0.1 m; the scale was ticked 0.01 ... 0.09 only."""
    from types import SimpleNamespace

    g = csb.workspace
    err = np.geomspace(2e-5, 0.1, math.prod(g.shape)).reshape(g.shape)  # [ix, iy]
    plots.sag_error_map(csb.robot, SimpleNamespace(grid=g, sag_error=err, scenario="CSB", boundary_segments=[]),
                        tmp_path / "e.png")
    values = [v for v in (_number(t.get_text()) for t in pages[-1].texts) if v is not None]
    assert any(0 < v <= 1e-4 for v in values) and any(1e-3 <= v < 1e-2 for v in values)


def test_path_lambda_range_shows_the_cables(pages, tmp_path):
    """Eight cables between 0.9993 and 0.9998 under Lambda_max = 1.1: the y range is theirs (the
    bound noted off the plot); with the bound near them, it is shown."""
    t = np.linspace(0.0, 10.0, 50)
    lam = 0.99955 + 0.0002 * np.sin(t[:, None] / 2 + np.arange(8))
    plots.path_lambda_figure(t, lam, 1.1, [], tmp_path / "l.png", "test")
    ax = pages[-1].axes[0]
    lo, hi = ax.get_ylim()
    assert lo < lam.min() and hi > lam.max() and (lam.max() - lam.min()) / (hi - lo) > 0.7
    labels = [x.get_text() for lg in pages[-1].legends for x in lg.get_texts()]
    assert any("Λₘₐₓ = 1.1" in s and "off the plot" in s for s in labels)
    plots.path_lambda_figure(t, lam, 1.0001, [], tmp_path / "l.png", "test")
    lo, hi = pages[-1].axes[0].get_ylim()
    assert lo < lam.min() and hi > 1.0001


def _inside(box, P, pad=0.5) -> bool:
    """Does any point of the polyline P (display coordinates, densified to 0.5 px) lie in box?"""
    for a, b in zip(P[:-1], P[1:]):
        k = max(2, int(np.hypot(*(b - a)) / 0.5) + 1)
        q = a + np.linspace(0.0, 1.0, k)[:, None] * (b - a)
        if np.any((q[:, 0] > box.x0 - pad) & (q[:, 0] < box.x1 + pad) & (q[:, 1] > box.y0 - pad)
                  & (q[:, 1] < box.y1 + pad)):
            return True
    return False


def _labels_clear(fig) -> list[str]:
    """The tension labels (texts ending ' N') of a 2-D solution figure, checked clear of every
    line of the axes and of each other."""
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    ax = fig.axes[0]
    texts = [t for t in ax.texts if t.get_text().endswith(" N")]
    boxes = [t.get_window_extent(r) for t in texts]
    lines = [ax.transData.transform(np.asarray(ln.get_xydata(), float)) for ln in ax.get_lines()
             if ln.get_linestyle() not in ("None", "none") and len(ln.get_xydata()) > 1]
    frame = ax.get_window_extent(r)
    for t, b in zip(texts, boxes):
        assert not any(_inside(b, P) for P in lines), t.get_text()
        assert frame.x0 <= b.x0 and b.x1 <= frame.x1 and frame.y0 <= b.y0 and b.y1 <= frame.y1, t.get_text()
    for i, b in enumerate(boxes):
        assert not any(b.overlaps(c) for c in boxes[i + 1:])
    return [t.get_text() for t in texts]


def test_csb_ik_tension_labels_sit_off_the_cables(csb, pages, tmp_path):
    """The issue's CSB ik plot: four cables meeting at (0.5, -1.2125), cable 2 vertical."""
    from cdpm_nlp import InverseSolver

    r = InverseSolver(csb.robot, csb.inverse).solve((0.5, -1.2125))
    plots.solution_figure(csb.robot, r.cables, r.position, tmp_path / "p.png", "CSB")
    assert len(_labels_clear(pages[-1])) == 4


def test_rigid_solution_labels_name_both_ends(pages, tmp_path):
    from cdpm_nlp.inverse.pose import BodyInverse

    sc = load_scenario("scenarios/planar_rigid4.yaml")
    res = BodyInverse(sc.robot, sc.inverse).solve([2.0, 1.5], np.zeros(1))
    plots.solution_figure(sc.robot, res.cables, res.position, tmp_path / "p.png", "rigid")
    texts = _labels_clear(pages[-1])
    c = res.cables[0]
    assert texts[0] == f"1: {c.tension_anchor:.4g} / {c.tension_end:.4g} N"
    legend = [t.get_text() for lg in pages[-1].legends for t in lg.get_texts()]
    assert any("tension at the anchor / at the platform" in t for t in legend)
