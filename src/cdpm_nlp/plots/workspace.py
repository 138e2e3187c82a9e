"""Workspace maps (``plots``) of every robot kind from one ``workspace.result.WorkspaceResult``:
reachability, required Lambda*, sag error and per-cable quantities over the grid. A planar grid is
one panel; a spatial grid is a row of z-slices of the same map (one colour scale for all of them).
Arrays are indexed [ix, iy(, iz)(, cable)] as in the result."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cdpm_nlp.model.robot import Robot
from cdpm_nlp.plots._layout import (ANCHOR_KW, BOUNDARY_KW, TICK_LEN, TICK_PAD, _Page, _axis_labels, _axis_ticks,
                                    _bounds, _box, _cb_room, _cells, _colorbar, _finite, _gc_paused, _image, _legend,
                                    _mpl, _norm, _note, _plain, _view, _xmap, _y_room, _ymap)
from cdpm_nlp.workspace.measure import UNITS_MD

TICK_FS, LABEL_FS = 9, 10  # single maps: tick labels; axis and colour-scale labels [pt]
MAP_TICKS_PER_IN, PANEL_TICKS_PER_IN = 0.75, 0.55  # [in] between ticks, about
MAP_SIZE, SLICE_SIZE, CABLE_SIZE = 4.6, 3.2, 2.9  # longer side of a map's box: one map, a z-slice, a cable's [in]
SLICE_COLS = 3  # z-slices per row


# ---------------------------------------------------------------------------------------------- the grid
def _slices(robot: Robot, res) -> list[tuple[str, tuple]]:
    """(panel title, index into a result's arrays) per panel: the whole planar grid, or each z."""
    if robot.dim != 3:
        return [("", (slice(None), slice(None)))]
    zs = res.grid.values()[2]
    return [(f"z = {z:g} m", (slice(None), slice(None), k)) for k, z in enumerate(zs)]


def _rows(a) -> np.ndarray:
    """A result's array [ix, iy, ...] as the maps draw it, rows of y: [iy, ix, ...]."""
    a = np.asarray(a)
    return np.swapaxes(a, 0, 1) if a.ndim >= 2 else a


def _grid_setup(robot: Robot, res):
    """Grid coordinates, cell size, image extent (None without finite coordinates) and the bounds
    (x, y) of everything drawn on a map."""
    xs = np.asarray(res.grid.xs, dtype=float).ravel()
    ys = np.asarray(res.grid.ys, dtype=float).ravel()
    a = robot.anchors
    fx, fy = _finite(xs), _finite(ys)
    if fx.size and fy.size:
        x0, x1, y0, y1 = _bounds([(a[:, 0], a[:, 1]), ((fx.min(), fx.max()), (fy.min(), fy.max()))])
        dx, dy = _cells(fx, fy, max(x1 - x0, y1 - y0))
        extent = (float(fx.min()) - dx / 2, float(fx.max()) + dx / 2,
                  float(fy.min()) - dy / 2, float(fy.max()) + dy / 2)
        bounds = _bounds([(a[:, 0], a[:, 1]), (extent[:2], extent[2:])])
    else:
        bounds = _bounds([(a[:, 0], a[:, 1])])
        dx = dy = 0.02 * max(bounds[1] - bounds[0], bounds[3] - bounds[2])
        extent = None
    return xs, ys, dx, dy, extent, bounds


def _grid_shaped(z, ys, xs) -> bool:
    return np.ndim(z) >= 2 and np.shape(z)[:2] == (ys.size, xs.size) and ys.size > 0 and xs.size > 0


def _range(z) -> tuple[float, float] | None:
    """(min, max) of the finite values, widened when they are all equal; None without any."""
    f = _finite(z)
    if f.size == 0:
        return None
    lo, hi = float(f.min()), float(f.max())
    if not hi > lo:
        d = max(abs(lo) * 1e-3, 1e-9)
        lo, hi = lo - d, hi + d
    return lo, hi


def _decorate(page, ax, box, robot: Robot, res, view, fontsize=8) -> None:
    """Limits, anchors (numbered, as figure text: cheaper than annotations; a spatial robot's seen
    from above) and the boundary Lambda* = Lambda_max (planar point mass)."""
    ax.set_xlim(*view[0])
    ax.set_ylim(*view[1])
    a = robot.anchors
    ax.plot(a[:, 0], a[:, 1], "s", color="k", ms=6, zorder=5)
    X, Y = _xmap(box, view[0])(a[:, 0]), _ymap(box, view[1])(a[:, 1])
    for i in range(robot.n):
        page.text(X[i] + 4 / 72, Y[i] + 3 / 72, f"{i + 1}", ha="left", va="bottom", fontsize=fontsize)
    seg = [s for s in (getattr(res, "boundary_segments", None) or []) if np.all(np.isfinite(np.asarray(s, float)))]
    if seg:
        ax.add_collection(_mpl()["LineCollection"](seg, colors="tab:orange", linewidths=1.8, zorder=4))


def _frame(page, box, view, tick_fs, fs, per_in, xlabel=True, ylabel=True) -> None:
    ytw = _axis_ticks(page, box, view, tick_fs, per_in)
    _axis_labels(page, box, tick_fs, fs, ytw, xlabel=xlabel, ylabel=ylabel)


# ---------------------------------------------------------------------------------------------- pages
class _Panels:
    """A page of map panels: ``count`` boxes of the grid's aspect, ``cols`` to a row, each with its
    title above (when ``titled``), and a colour scale right of each panel (``scales``: norms, one
    per panel or None) or right of the top row (``scale``: one norm for the page); ``top``: room
    [in] for the page's title. One untitled panel is the paper's map layout. ``boxes``: (left,
    bottom, width, height) [in] per panel."""

    def __init__(self, robot: Robot, res, count: int, cols: int, size: float, titled: bool, tick_fs: float,
                 fs: float, per_in: float, scale=None, scales=None, legend_rows: int = 0, top: float = 0.41,
                 label: str = "") -> None:
        self.xs, self.ys, self.dx, self.dy, self.extent, bounds = _grid_setup(robot, res)
        self.tick_fs, self.fs, self.per_in = tick_fs, fs, per_in
        bw, bh = _box(bounds, size)
        self.view = _view(bounds, bw, bh)
        self.cols = cols
        self.rows = rows = max(1, math.ceil(count / cols))
        left = _y_room(self.view, bh, tick_fs, fs, per_in) + (0.1 if count == 1 else 0.0)
        bottom = TICK_LEN + TICK_PAD + 1.2 * tick_fs / 72 + 1.3 * fs / 72 + (0.12 if count == 1 else 0.08)
        head = 0.28 if titled else 0.0
        legend_h = 0.12 + 0.19 * legend_rows if legend_rows else 0.0
        gap = 0.12 if count > 1 else 0.0  # after each panel
        if scales is not None:  # a scale right of every panel
            cb_gap, cb_w = 0.12, 0.14
            cb_room = max([_cb_room(n, bh, tick_fs, fs, label) for n in scales if n is not None], default=0.0)
            cell_w = left + bw + cb_gap + cb_w + cb_room + gap
            W, x0 = cols * cell_w + 0.1, 0.1
        else:  # at most one scale, right of the top row
            cb_gap, cb_w = 0.2, 0.18
            cell_w = left + bw + gap
            right = 0.3 + (cb_gap + cb_w + _cb_room(scale, bh, tick_fs, fs, label) if scale is not None else 0.0)
            W = max(cols * cell_w + right, 6.0)
            x0 = 0.5 * (W - cols * cell_w - right)  # centred when the title sets the width
        cell_h = bottom + bh + head
        self.page = _Page(W, legend_h + rows * cell_h + top)
        self.boxes = [(x0 + c * cell_w + left, legend_h + (rows - 1 - r) * cell_h + bottom, bw, bh)
                      for r, c in (divmod(j, cols) for j in range(count))]
        self.cb = lambda box: (box[0] + bw + cb_gap, box[1], cb_w, bh)
        self.scale_box = None if scale is None or not count else self.cb(self.boxes[min(cols, count) - 1])

    def panel(self, j: int, robot: Robot, res, title: str = ""):
        """Panel j's axes, decorated; its title above it."""
        box = self.boxes[j]
        ax = self.page.axes(box)
        _decorate(self.page, ax, box, robot, res, self.view)
        if title:
            self.page.text(box[0] + box[2] / 2, box[1] + box[3] + 0.06, title, ha="center", va="bottom", fontsize=9)
        return ax, box

    def ticks(self, j: int, count: int) -> None:
        r, c = divmod(j, self.cols)
        _frame(self.page, self.boxes[j], self.view, self.tick_fs, self.fs, self.per_in,
               xlabel=r == self.rows - 1 or j + self.cols >= count, ylabel=c == 0)


def _page_for(robot: Robot, res, slices, **kw) -> _Panels:
    """The panels of one map: a planar grid's one map, or a spatial grid's z-slices."""
    one = len(slices) == 1
    return _Panels(robot, res, len(slices), min(len(slices), SLICE_COLS), MAP_SIZE if one else SLICE_SIZE,
                   not one, TICK_FS if one else 8, LABEL_FS if one else 9, MAP_TICKS_PER_IN if one
                   else PANEL_TICKS_PER_IN, **kw)


def _size_text(robot: Robot, res) -> str:
    """The reachable area inside the refined boundary (planar point mass), else the grid's measure."""
    if robot.planar_point:
        area = math.nan if getattr(res, "area", None) is None else float(res.area)
        frac = float(getattr(res, "area_fraction", math.nan))
        return f"reachable area {area:.4g} m² inside the refined boundary" + (
            f" ({100 * frac:.1f}% of the grid box)" if math.isfinite(frac) else " (the grid has no area)")
    m = res.measure
    if m is None:
        return "no reachable measure (the grid is a single point)"
    e = f"{m.estimate:.4g}" if abs(m.estimate) < 1e4 else f"{m.estimate:.0f}"
    return (f"reachable {e} {UNITS_MD[m.dimension]} ({100 * m.fraction:.1f}% of the grid box, "
            f"trapezoid estimate over the grid points)")


# ---------------------------------------------------------------------------------------------- maps
@_gc_paused
def reachability_map(robot: Robot, res, path: Path) -> Path:
    """Paper Fig. 6 analogue: reached (black), needs a larger sag bound (red), no Lambda reaches
    it (grey), failed (magenta); the boundary Lambda* = Lambda_max refined along grid lines."""
    st_all = np.asarray(res.status).astype(str)
    req_all = np.asarray(res.required_lambda, dtype=float)
    lm = f"{res.lambda_max:g}"
    if req_all.shape != st_all.shape:
        req_all = np.full(st_all.shape, np.nan)
    finite = np.isfinite(req_all)
    groups = [
        ((st_all == "reached"), dict(color="k", marker="o"), f"reached, all Λᵢ ≤ {lm}"),
        ((st_all == "unreachable") & finite, dict(color="tab:red", marker="o"), f"needs Λₘₐₓ > {lm}"),
        ((st_all == "unreachable") & ~finite, dict(color="0.6", marker="x"), "unreachable for every Λₘₐₓ"),
        ((st_all == "failed"), dict(color="m", marker="D"), "solver failed"),
    ]
    groups = [g for g in groups if np.any(g[0])]
    has_boundary = bool(getattr(res, "boundary_segments", None))
    slices = _slices(robot, res)
    p = _page_for(robot, res, slices, legend_rows=math.ceil((len(groups) + 1 + has_boundary) / 2),
                  top=0.22 + 0.19 * 2)
    shaped = bool(st_all.size) and st_all.ndim == robot.dim and _rows(st_all[slices[0][1]]).shape == (p.ys.size, p.xs.size)
    for j, (name, sl) in enumerate(slices):
        ax, box = p.panel(j, robot, res, name)
        if shaped:
            X, Y = np.meshgrid(p.xs, p.ys)
            # marker size follows the grid spacing: about half a cell, in points
            pts_per_m = 72.0 * box[2] / (p.view[0][1] - p.view[0][0])
            ms = float(np.clip(0.45 * min(p.dx, p.dy) * pts_per_m, 0.8, 4.0))
            for mask, kw, _label in groups:
                m = _rows(mask[sl])
                ax.plot(X[m], Y[m], ls="none", ms=ms, **kw)
        if not shaped or not groups:
            _note(ax, "no targets")
        p.ticks(j, len(slices))
    if not shaped:
        groups = []
    entries = [(f"{label} ({int(mask.sum())})", dict(kw, ls="none", ms=4.0)) for mask, kw, label in groups]
    entries.append(("anchors", ANCHOR_KW))
    if has_boundary:
        entries.append(("boundary Λ* = Λₘₐₓ", BOUNDARY_KW))
    _legend(p.page, entries)
    p.page.text(p.page.w / 2, p.page.h - 0.12, f"{_plain(res.scenario)}: reachability at Λₘₐₓ = {lm}\n"
                f"{_size_text(robot, res)}", ha="center", va="top", fontsize=10)
    return p.page.save(path)


@_gc_paused
def required_lambda_map(robot: Robot, res, path: Path) -> Path:
    """Heat map of the required sag Lambda* (power-law colour scale, Lambda_max marked on it), with
    the boundary."""
    return _scalar_map(robot, res, np.asarray(res.required_lambda, dtype=float), path,
                       "required sag Λ* = min over solutions of maxᵢ L₀,ᵢ / lᵢ [-]",
                       f"{_plain(res.scenario)}: required aspect ratio Λ* (blank: no Λ reaches the target)",
                       "no target has a finite Λ*", power=0.35, mark=res.lambda_max)


@_gc_paused
def sag_error_map(robot: Robot, res, path: Path) -> Path:
    """Heat map of the position error of straight-cable lengths (what ignoring sag costs) [m]."""
    return _scalar_map(robot, res, np.asarray(res.sag_error, dtype=float), path,
                       "position error of straight-cable lengths [m]",
                       f"{_plain(res.scenario)}: where straight-cable lengths miss the target "
                       f"(blank: no straight-cable answer)", "no target has a straight-cable answer", power=0.5,
                       log=True)


def _scalar_map(robot: Robot, res, z, path: Path, label: str, title: str, empty: str, power: float,
                mark: float | None = None, log: bool = False) -> Path:
    """One scalar field over the grid (power-law colour scale; ``log``: logarithmic where the
    positive values span a decade or more, values below the least positive one at its colour),
    with anchors and boundary; one scale for every z-slice."""
    slices = _slices(robot, res)
    xs, ys = np.asarray(res.grid.xs).ravel(), np.asarray(res.grid.ys).ravel()
    shaped = np.ndim(z) == robot.dim and _grid_shaped(_rows(z), ys, xs)
    rng = _range(z) if shaped else None
    pos = _finite(z)[_finite(z) > 0] if rng is not None and log else np.empty(0)
    if pos.size and pos.max() >= 10 * pos.min():
        rng = (float(pos.min()), float(pos.max()))
        z = np.where(np.isfinite(z), np.maximum(z, rng[0]), np.nan)
    # a power norm spreads the colours over the many targets close to the field's minimum
    norm = _norm(*rng, power=power, log=log) if rng is not None else None
    p = _page_for(robot, res, slices, scale=norm, legend_rows=1, top=0.22 + 0.19, label=label)
    for j, (name, sl) in enumerate(slices):
        ax, _ = p.panel(j, robot, res, name)
        if norm is not None:
            _image(ax, _rows(z[sl]), p.extent, "viridis", norm)
        else:
            _note(ax, empty)
        p.ticks(j, len(slices))
    if norm is not None:
        _colorbar(p.page, p.scale_box, "viridis", norm, label, p.tick_fs, p.fs, mark=mark)
    entries = [("anchors", ANCHOR_KW)]
    if getattr(res, "boundary_segments", None):
        entries.append(("boundary Λ* = Λₘₐₓ", BOUNDARY_KW))
    _legend(p.page, entries)
    p.page.text(p.page.w / 2, p.page.h - 0.12, title, ha="center", va="top", fontsize=10)
    return p.page.save(path)


@_gc_paused
def cable_maps(robot: Robot, res, quantity: str, label: str, path: Path, title: str) -> Path:
    """One panel per cable (and z-slice): a per-cable quantity over the reached targets (Figs. 3/5
    analogues); one colour scale per cable."""
    n = robot.n
    slices = _slices(robot, res)
    data = np.asarray(getattr(res, quantity), dtype=float)
    xs, ys = np.asarray(res.grid.xs).ravel(), np.asarray(res.grid.ys).ravel()
    ok = (data.ndim == robot.dim + 1 and data.shape[-1] >= n
          and _grid_shaped(_rows(data[slices[0][1]]), ys, xs))
    ranges = [_range(data[..., i]) if ok else None for i in range(n)]
    norms = [None if r is None else _norm(*r) for r in ranges]
    cols = min(n, 4)
    panels = [(i, name, sl) for name, sl in slices for i in range(n)]
    p = _Panels(robot, res, len(panels), cols, CABLE_SIZE, True, 8, 9, PANEL_TICKS_PER_IN, scales=norms, top=0.42,
                label=_plain(label))
    for j, (i, name, sl) in enumerate(panels):
        ax, box = p.panel(j, robot, res, f"cable {i + 1}" + (f", {name}" if name else ""))
        if norms[i] is not None:
            _image(ax, _rows(data[sl][..., i]), p.extent, "plasma", norms[i])
            _colorbar(p.page, p.cb(box), "plasma", norms[i], _plain(label), p.tick_fs, p.fs)
        else:
            _note(ax, "no reached target")
        p.ticks(j, len(panels))
    p.page.text(p.page.w / 2, p.page.h - 0.1, _plain(title), ha="center", va="top", fontsize=11)
    return p.page.save(path)
