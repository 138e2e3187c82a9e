"""One figure function per figure for every robot kind: each draws a planar point mass, a planar
rigid platform, a spatial point mass and a spatial rigid platform into a PNG, without a warning.
Synthetic cable states and sweep results on small grids: no solver runs here."""
import warnings

import numpy as np
import pytest

from cdpm_nlp import plots
from cdpm_nlp.direct.result import cable_states
from cdpm_nlp.model.scenario import load_scenario
from cdpm_nlp.model.scenario_types import WorkspaceGrid
from cdpm_nlp.plots.robot import cable_arrays, cable_profiles, platform_polygons
from cdpm_nlp.workspace.result import WorkspaceResult

KINDS = {"planar-point": "csb", "planar-rigid": "planar_rigid4", "spatial-point": "crane4",
         "spatial-rigid": "cogiro8"}


@pytest.fixture(scope="module", params=list(KINDS), ids=list(KINDS))
def kind(request):
    sc = load_scenario(f"scenarios/{KINDS[request.param]}.yaml")
    return request.param, sc


def _cables(robot, position):
    """Cable states of taut cables from the anchors to the attachment points at ``position``
    (orientation zero): 10 N along each chord, L0 the chord."""
    P = robot.attachment_world(position, np.zeros(robot.n_angles))
    d = P - robot.anchors
    L0 = np.linalg.norm(d, axis=1)
    T = 10.0 * d / L0[:, None]
    return cable_states(robot, position, np.zeros(robot.n_angles), T[:, :-1], T[:, -1], L0)


def _position(sc):
    return np.asarray(sc.targets[0].position, dtype=float)


def _grid(sc) -> WorkspaceGrid:
    """A 3 x 2 (x 2) grid inside the scenario's workspace box."""
    return WorkspaceGrid(tuple((lo, hi, n) for (lo, hi, _), n in zip(sc.workspace.axes, (3, 2, 2))),
                         sc.workspace.orientation)


def _result(sc) -> WorkspaceResult:
    grid, n = _grid(sc), sc.robot.n
    shape = grid.shape
    status = np.full(shape, "reached", dtype="<U11")
    status.flat[0], status.flat[-1] = "unreachable", "failed"
    req = np.linspace(0.999, 1.2, status.size).reshape(shape)
    per = np.where((status == "reached")[..., None], np.linspace(1.0, 2.0, status.size * n).reshape(*shape, n), np.nan)
    return WorkspaceResult("test", grid, 1.1, "sum", status, req, per, per * 10, per * 11, per, per * 1.001,
                           sag_error=np.geomspace(1e-5, 1e-2, status.size).reshape(shape))


def _check_png(path):
    from PIL import Image

    assert path.is_file() and path.stat().st_size > 1000
    with Image.open(path) as im:
        im.verify()


def _quiet(fn, *args):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return fn(*args)


def test_profiles_end_where_the_cables_are_attached(kind):
    """The drawn cables are the closed form: a cable's profile starts at its anchor and its end is
    the same closed form at S = L0; a rigid platform's outline passes through every attachment."""
    _, sc = kind
    r = sc.robot
    cables = _cables(r, _position(sc))
    profs = cable_profiles(r, *cable_arrays(r, cables))
    assert len(profs) == r.n and all(p.shape[1] == r.dim for p in profs)
    np.testing.assert_allclose([p[0] for p in profs], r.anchors, atol=1e-12)
    ends = np.array([p[-1] for p in profs])
    polys = platform_polygons(r, ends)
    assert bool(polys) == r.rigid
    for i in range(r.n) if r.rigid else ():
        assert min(np.min(np.linalg.norm(q - ends[i], axis=1)) for q in polys) < 1e-12


def test_robot_figures_draw_every_kind(kind, tmp_path):
    name, sc = kind
    r, pos = sc.robot, _position(sc)
    cables = _cables(r, pos)
    _check_png(_quiet(plots.solution_figure, r, cables, pos, tmp_path / "s.png", f"{name} $x$"))
    cases = [{"label": "a", "target": pos, "dk": cables, "ik": cables, "note": "both"},
             {"label": "b", "target": pos, "dk": None, "ik": cables},
             {"label": "c", "target": pos, "dk": None, "ik": None, "note": "unreachable"}]
    _check_png(_quiet(plots.configuration_figure, r, cases, tmp_path / "c.png", name))
    _check_png(_quiet(plots.configuration_figure, r, [], tmp_path / "c0.png", name))
    k = 6
    path = pos + np.linspace(0.0, 0.1, k)[:, None] * np.ones(r.dim)
    reached = np.ones(k, dtype=bool)
    reached[3] = False
    configs = [(0.0, cable_arrays(r, cables)), (1.0, cable_arrays(r, _cables(r, path[-1])))]
    _check_png(_quiet(plots.path_robot_figure, r, path, reached, configs, tmp_path / "p.png", name))
    _check_png(_quiet(plots.path_robot_figure, r, np.empty((0, r.dim)), [], [], tmp_path / "p0.png", name))


def test_workspace_maps_draw_every_kind(kind, tmp_path):
    name, sc = kind
    r, res = sc.robot, _result(sc)
    out = tmp_path
    for fn in (plots.reachability_map, plots.required_lambda_map, plots.sag_error_map):
        _check_png(_quiet(fn, r, res, out / f"{fn.__name__}.png"))
    _check_png(_quiet(plots.cable_maps, r, res, "tension_end", "tension [N]", out / "t.png", name))


def test_spatial_maps_are_z_slices_of_one_scale(monkeypatch, tmp_path):
    """A spatial grid of two z-levels: two panels of one map, one colour scale for both."""
    from cdpm_nlp.plots import _layout

    figs = []
    monkeypatch.setattr(_layout._Page, "save", lambda self, path: figs.append(self.fig) or path)
    sc = load_scenario("scenarios/crane4.yaml")
    res = _result(sc)
    plots.required_lambda_map(sc.robot, res, tmp_path / "r.png")
    fig = figs[-1]
    assert len(fig.axes) == 2 and len(fig.images) == 1  # two panels, one colour scale (a figure image)
    z = [t.get_text() for t in fig.texts if t.get_text().startswith("z = ")]
    assert z == [f"z = {v:g} m" for v in res.grid.values()[2]]
    plots.cable_maps(sc.robot, res, "length", "L [m]", tmp_path / "l.png", "lengths")
    assert len(figs[-1].axes) == len(figs[-1].images) == sc.robot.n * 2  # a panel and its scale per cable and z
