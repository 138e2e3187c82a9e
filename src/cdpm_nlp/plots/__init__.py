"""Figures (the only package that imports matplotlib; body robots' figures are in plots/body.py).

Made to be quick, since every workspace report writes five of them:

- importing this module is cheap: matplotlib (about 0.3-0.5 s to import) is loaded on the first
  figure, or ahead of time with :func:`preload`;
- each figure is a ``matplotlib.figure.Figure`` on its own Agg canvas (no pyplot, no global
  figure state), laid out at fixed positions computed here in inches, and drawn once: no
  ``bbox_inches="tight"`` or ``tight_layout`` (each a full extra layout pass);
- the maps draw their own ticks, tick labels, axis labels and colorbars as plain figure text and
  one line collection per figure: matplotlib's axis machinery costs about 20 ms per axes and
  draw, most of a figure's time;
- heat maps are ``imshow`` images (nearest); text is plain Unicode (no mathtext parser); the
  PNG is RGB at a fast zlib level.

Every function accepts empty input (no targets, a single row or column of the grid, no finite
value) and then draws what exists with a note instead of failing.
"""
from __future__ import annotations

import gc
import io
import math
import threading
from functools import wraps
from pathlib import Path

import numpy as np

from ..io import atomic_write
from ..robot import Robot

DPI = 100  # pixels per inch of the PNG files
PNG_COMPRESS_LEVEL = 3  # zlib level: files about 10% larger than at the default 6, written 30% faster
TICK_LEN = 3.5 / 72  # [in] tick marks, outward
TICK_PAD = 3.0 / 72  # [in] between a tick mark and its label

_MPL: dict = {}


def _mpl() -> dict:
    """matplotlib's pieces used here, imported on first use."""
    if not _MPL:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.collections import LineCollection
        from matplotlib.colors import Normalize, PowerNorm
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D
        from matplotlib.ticker import MaxNLocator

        _MPL.update(Figure=Figure, Canvas=FigureCanvasAgg, LineCollection=LineCollection, Line2D=Line2D,
                    Normalize=Normalize, PowerNorm=PowerNorm, MaxNLocator=MaxNLocator)
    return _MPL


def _gc_paused(fn):
    """Run ``fn`` with the cyclic garbage collector paused: a figure allocates thousands of small
    objects, and in a process holding a solver and a sweep's results the collections this
    triggers cost 5-10% of the figure's time. Collection resumes afterwards as usual."""
    @wraps(fn)
    def run(*args, **kwargs):
        if not gc.isenabled():
            return fn(*args, **kwargs)
        gc.disable()
        try:
            return fn(*args, **kwargs)
        finally:
            gc.enable()

    return run


def preload() -> None:
    """Import matplotlib and load its font now (e.g. while waiting for a sweep), so that the first
    figure does not pay for it."""
    _mpl()
    from matplotlib import font_manager

    font_manager.get_font(font_manager.findfont(font_manager.FontProperties()))


def _plain(text) -> str:
    """A caller's text shown as it is: a '$' would start matplotlib's mathtext."""
    return str(text).replace("$", r"\$")


class _Page:
    """A figure of w x h inches; boxes (left, bottom, width, height) in inches from its bottom left."""

    def __init__(self, w: float, h: float) -> None:
        m = _mpl()
        self.w, self.h = float(w), float(h)
        self.fig = m["Figure"](figsize=(self.w, self.h), dpi=DPI, facecolor="white")
        m["Canvas"](self.fig)
        # polylines [in] drawn as one collection each: tick marks, colour-scale frames, marks on them
        self.ticks: list = []
        self.frames: list = []
        self.marks: list = []

    def axes(self, box, ticks: bool = False):
        """Axes in ``box``; without matplotlib's ticks unless ``ticks``."""
        l, b, w, h = box
        ax = self.fig.add_axes((l / self.w, b / self.h, w / self.w, h / self.h))
        if not ticks:
            ax.xaxis.set_visible(False)
            ax.yaxis.set_visible(False)
        return ax

    def text(self, x: float, y: float, s: str, **kw):
        return self.fig.text(x / self.w, y / self.h, s, **kw)

    def save(self, path: Path) -> Path:
        LC = _mpl()["LineCollection"]
        for lines, kw in ((self.marks, dict(colors="tab:orange", linewidths=2.0, zorder=3)),
                          (self.frames, dict(colors="k", linewidths=0.8, zorder=3)),
                          (self.ticks, dict(colors="k", linewidths=0.8, zorder=3))):
            if lines:
                self.fig.add_artist(LC(lines, transform=self.fig.dpi_scale_trans, **kw))
        canvas = self.fig.canvas

        def writer(tmp: Path) -> None:
            from PIL import Image

            canvas.draw()
            rgba = np.asarray(canvas.buffer_rgba())
            # opaque white background: RGB is a quarter less to compress than RGBA
            Image.fromarray(np.ascontiguousarray(rgba[..., :3])).save(
                tmp, format="png", compress_level=PNG_COMPRESS_LEVEL, dpi=(DPI, DPI))

        if _CAPTURE.on:  # ``render``: the PNG's bytes, no file
            buf = io.BytesIO()
            writer(buf)
            _CAPTURE.png = buf.getvalue()
            return path
        return atomic_write(path, writer)


class _Capture(threading.local):
    on = False
    png = b""


_CAPTURE = _Capture()


def render(name: str, *args) -> bytes:
    """The PNG bytes of the figure function ``name`` of this module called with ``args`` (its
    path argument is not written): for drawing figures in worker processes (``report``)."""
    _CAPTURE.on, _CAPTURE.png = True, b""
    try:
        globals()[name](*args)
        return _CAPTURE.png
    finally:
        _CAPTURE.on = False


def _note(ax, text: str) -> None:
    ax.text(0.5, 0.3, text, transform=ax.transAxes, ha="center", va="center", fontsize=9, color="0.3",
            bbox=dict(boxstyle="round", fc="white", ec="0.7"), zorder=10)


# ---------------------------------------------------------------------------------------------- ticks
_CHAR_EM = {".": 0.32, "−": 0.84, "-": 0.84, " ": 0.32, "e": 0.62, "+": 0.84}


def _text_w(s: str, fontsize: float) -> float:
    """Width [in] of ``s`` in DejaVu Sans (digits 0.64 em), for placing labels without measuring."""
    return sum(_CHAR_EM.get(c, 0.64) for c in s) * fontsize / 72


def _tick_values(lo: float, hi: float, nbins: int) -> np.ndarray:
    if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
        return np.empty(0)
    v = _mpl()["MaxNLocator"](nbins=max(1, nbins), steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
    eps = 1e-9 * (hi - lo)
    return v[(v >= lo - eps) & (v <= hi + eps)]


def _tick_labels(values) -> list[str]:
    """Labels with as many decimals as the ticks need, matplotlib's minus sign; %g beyond 1e5 or
    below 1e-3."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return []
    scale = float(np.max(np.abs(v)))
    if scale == 0:
        return ["0" for _ in v]
    step = float(np.min(np.diff(v))) if v.size > 1 else scale
    if scale >= 1e5 or scale < 1e-3 or step < 1e-6 * scale:
        out = [f"{x:.4g}" for x in v]
    else:
        dec = next((d for d in range(0, 10) if np.all(np.abs(np.round(v, d) - v) <= 1e-6 * step)), 10)
        out = [f"{0.0 if abs(x) < 1e-9 * step else x:.{dec}f}" for x in v]
    return [s.replace("-", "−") for s in out]


def _xmap(box, lim):
    l, _, w, _ = box
    return lambda x: l + (np.asarray(x, float) - lim[0]) / (lim[1] - lim[0]) * w


def _ymap(box, lim):
    _, b, _, h = box
    return lambda y: b + (np.asarray(y, float) - lim[0]) / (lim[1] - lim[0]) * h


def _axis_ticks(page, box, view, fs: float, per_in: float) -> float:
    """Ticks and tick labels below and left of an axes box (matplotlib's default look); returns
    the width [in] of the widest y tick label."""
    l, b, w, h = box
    xv = _tick_values(*view[0], int(w / per_in))
    yv = _tick_values(*view[1], int(h / per_in))
    X, Y = _xmap(box, view[0])(xv), _ymap(box, view[1])(yv)
    page.ticks += [[(x, b), (x, b - TICK_LEN)] for x in X] + [[(l, y), (l - TICK_LEN, y)] for y in Y]
    for x, s in zip(X, _tick_labels(xv)):
        page.text(x, b - TICK_LEN - TICK_PAD, s, ha="center", va="top", fontsize=fs)
    ylab = _tick_labels(yv)
    for y, s in zip(Y, ylab):
        page.text(l - TICK_LEN - TICK_PAD, y, s, ha="right", va="center_baseline", fontsize=fs)
    return max((_text_w(s, fs) for s in ylab), default=0.0)


def _axis_labels(page, box, tick_fs: float, fs: float, ytick_w: float, xlabel=True, ylabel=True) -> None:
    l, b, w, h = box
    if xlabel:
        page.text(l + w / 2, b - TICK_LEN - TICK_PAD - 1.2 * tick_fs / 72 - 0.03, "x [m]", ha="center", va="top",
                  fontsize=fs)
    if ylabel:
        page.text(l - TICK_LEN - TICK_PAD - ytick_w - 0.07, b + h / 2, "y [m]", rotation=90, ha="right",
                  va="center", fontsize=fs)


def _y_room(view, box_h: float, tick_fs: float, fs: float, per_in: float) -> float:
    """Room [in] left of an axes box for its y tick labels and label."""
    labels = _tick_labels(_tick_values(*view[1], int(box_h / per_in)))
    return TICK_LEN + TICK_PAD + max((_text_w(s, tick_fs) for s in labels), default=0.0) + 0.07 + 1.2 * fs / 72 + 0.05


def _norm(lo: float, hi: float, power: float | None = None):
    m = _mpl()
    return m["PowerNorm"](gamma=power, vmin=lo, vmax=hi) if power and lo > 0 else m["Normalize"](vmin=lo, vmax=hi)


def _cb_values(norm, h: float):
    v = _tick_values(norm.vmin, norm.vmax, max(3, int(h / 0.35)))
    return v, _tick_labels(v)


def _cb_room(norm, h: float, tick_fs: float, fs: float) -> float:
    """Room [in] right of a colorbar for its tick labels and label."""
    _, labels = _cb_values(norm, h)
    return TICK_LEN + TICK_PAD + max((_text_w(s, tick_fs) for s in labels), default=0.0) + 0.08 + 1.2 * fs / 72


def _colorbar(page, box, cmap: str, norm, label: str, tick_fs: float, fs: float, mark: float | None = None) -> None:
    """A vertical colour scale in ``box`` [in], drawn as a figure image and a frame (an Axes would
    cost more than the rest of the scale): ticks at round values of the data, placed through
    ``norm`` (so a power norm's scale is as uneven as its colours); ``mark``: a value to draw as an
    orange line across the scale."""
    l, b, w, h = box
    x0, y0 = int(round(l * DPI)), int(round(b * DPI))
    x1, y1 = int(round((l + w) * DPI)), int(round((b + h) * DPI))
    ramp = np.repeat(((np.arange(y1 - y0) + 0.5) / max(y1 - y0, 1))[:, None], max(x1 - x0, 1), axis=1)
    page.fig.figimage(ramp, xo=x0, yo=y0, cmap=cmap, vmin=0.0, vmax=1.0, origin="lower")
    l, b, w, h = x0 / DPI, y0 / DPI, (x1 - x0) / DPI, (y1 - y0) / DPI  # on whole pixels, as the image
    page.frames.append([(l, b), (l + w, b), (l + w, b + h), (l, b + h), (l, b)])
    v, labels = _cb_values(norm, h)
    Y = b + np.asarray(norm(v), dtype=float) * h
    page.ticks += [[(l + w, y), (l + w + TICK_LEN, y)] for y in Y]
    for y, s in zip(Y, labels):
        page.text(l + w + TICK_LEN + TICK_PAD, y, s, ha="left", va="center_baseline", fontsize=tick_fs)
    if mark is not None and norm.vmin < mark < norm.vmax:
        y = b + float(norm(mark)) * h
        page.marks.append([(l, y), (l + w, y)])
    tw = max((_text_w(s, tick_fs) for s in labels), default=0.0)
    page.text(l + w + TICK_LEN + TICK_PAD + tw + 0.08, b + h / 2, label, rotation=90, ha="left", va="center",
              fontsize=fs)


# ---------------------------------------------------------------------------------------------- geometry
def _finite(a) -> np.ndarray:
    a = np.asarray(a, dtype=float).ravel()
    return a[np.isfinite(a)]


def _cells(xs, ys, span: float) -> tuple[float, float]:
    """Size of a grid cell [m]; a single row or column gets square cells, a single point a cell of
    2% of the plotted span."""
    def step(v):
        u = np.unique(_finite(v))
        return float(np.min(np.diff(u))) if u.size > 1 else 0.0

    dx, dy = step(xs), step(ys)
    dx = dx if dx > 0 else dy
    dy = dy if dy > 0 else dx
    if not dx > 0:
        dx = dy = 0.02 * span if span > 0 else 1.0
    return dx, dy


def _bounds(points: list) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) of the finite points (pairs of x and y arrays); a unit square without any."""
    x = np.concatenate([_finite(p[0]) for p in points])
    y = np.concatenate([_finite(p[1]) for p in points])
    if x.size == 0 or y.size == 0:
        return -0.5, 0.5, -0.5, 0.5
    return float(x.min()), float(x.max()), float(y.min()), float(y.max())


def _view(bounds, box_w: float, box_h: float, pad: float = 0.05):
    """Axis limits around ``bounds`` with equal scales in a box of box_w x box_h inches (they widen
    in one direction so that a metre is as long along x as along y)."""
    x0, x1, y0, y1 = bounds
    span = max(x1 - x0, y1 - y0)
    if not (math.isfinite(span) and span > 0):
        span = max(abs(x0), abs(y0), 1.0) * 0.1
    x0, x1, y0, y1 = x0 - pad * span, x1 + pad * span, y0 - pad * span, y1 + pad * span
    scale = max((x1 - x0) / box_w, (y1 - y0) / box_h)  # metres per inch
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    return (cx - 0.5 * scale * box_w, cx + 0.5 * scale * box_w), (cy - 0.5 * scale * box_h, cy + 0.5 * scale * box_h)


def _box(bounds, size: float) -> tuple[float, float]:
    """An axes box [in] whose longer side is ``size`` and whose aspect follows the data (within 1:2)."""
    x0, x1, y0, y1 = bounds
    wx, wy = x1 - x0, y1 - y0
    r = wy / wx if wx > 0 and wy > 0 else 1.0
    r = min(max(r, 0.5), 2.0)
    return (size, size * r) if r <= 1 else (size / r, size)


def _grid_setup(robot: Robot, res):
    """Grid coordinates, cell size, image extent (None without finite coordinates) and the bounds
    of everything drawn on a map."""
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
    """Limits, anchors (numbered, as figure text: cheaper than annotations) and the boundary
    Lambda* = Lambda_max."""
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


def _image(ax, z, extent, cmap, norm):
    return ax.imshow(np.ma.masked_invalid(z), origin="lower", extent=extent, cmap=cmap, norm=norm,
                     aspect="auto", interpolation="nearest", zorder=1)


def _legend_handles(entries):
    L2 = _mpl()["Line2D"]
    return [L2([], [], **kw, label=label) for label, kw in entries]


def _legend(page, entries, fontsize=7.5) -> None:
    page.fig.legend(handles=_legend_handles(entries), loc="lower center", bbox_to_anchor=(0.5, 0.06 / page.h),
                    ncol=2, fontsize=fontsize, framealpha=0.9)


ANCHOR_KW = dict(marker="s", color="k", ms=6, ls="none")
BOUNDARY_KW = dict(color="tab:orange", lw=1.8)


# ---------------------------------------------------------------------------------------------- figures
def _robot_axes(ax, robot: Robot) -> None:
    """Anchors numbered from 1, metre axes at equal scale, a light grid: the frame of every
    configuration drawing."""
    a = robot.anchors
    ax.plot(a[:, 0], a[:, 1], "s", color="k", ms=6)
    for i in range(robot.n):
        ax.annotate(f"{i + 1}", a[i], textcoords="offset points", xytext=(4, 5), fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)


@_gc_paused
def configuration_figure(robot: Robot, cases: list[dict], path: Path, title: str) -> Path:
    """Paper Figs. 2/4: per case, DK (blue) and IK (red) cable shapes, chords dashed grey.

    Each case: {"label", "target", "dk": (H, V, L0) or None, "ik": (H, V, L0) or None, "note"}.
    With no cases: the anchors alone, with a note.
    """
    from ..shapes import cable_profiles

    cases = list(cases)
    k = len(cases)
    cols = min(max(k, 1), 2)
    rows = max(1, math.ceil(k / cols))
    bw, bh = 4.4, 3.7  # panel box [in]
    left, gap_x, bottom, legend_h, head, gap_y = 0.75, 0.85, 0.5, 0.35, 0.55, 0.95
    W = left + cols * bw + (cols - 1) * gap_x + 0.3
    H = legend_h + bottom + rows * bh + (rows - 1) * gap_y + 0.5 + head
    page = _Page(W, H)
    a = robot.anchors
    drawn = set()
    for j in range(max(k, 1)):
        r, c = divmod(j, cols)
        ax = page.axes((left + c * (bw + gap_x), legend_h + bottom + (rows - 1 - r) * (bh + gap_y), bw, bh), ticks=True)
        case = cases[j] if k else None
        if case is not None:
            t = np.asarray(case["target"], dtype=float)
            for i in range(robot.n):
                ax.plot([a[i, 0], t[0]], [a[i, 1], t[1]], ls="--", color="0.6", lw=0.9)
            drawn.add("chords")
            for key, color in (("dk", "tab:blue"), ("ik", "tab:red")):
                sol = case.get(key)
                if sol is None:
                    continue
                profs = cable_profiles(robot, *sol)
                for prof in profs:
                    ax.plot(prof[:, 0], prof[:, 1], color=color, lw=1.6)
                ends = np.array([p[-1] for p in profs])
                ax.plot(*np.mean(ends, axis=0), "o", color=color, ms=5)
                drawn.add(key)
            if np.all(np.isfinite(t)):
                ax.plot(*t, "x", color="k", ms=8, mew=2)
                drawn.add("target")
            note = case.get("note")
            ax.set_title(f"case ({_plain(case.get('label', j + 1))}): target ({t[0]:g}, {t[1]:g}) m"
                         + (f"\n{_plain(note)}" if note else ""), fontsize=10)
        else:
            _note(ax, "no targets in the scenario")
        _robot_axes(ax, robot)
    entries = [(lab, kw) for key, lab, kw in (
        ("chords", "chords lᵢ", dict(ls="--", color="0.6", lw=0.9)),
        ("dk", "direct (DK)", dict(color="tab:blue", lw=1.6)),
        ("ik", "inverse (IK)", dict(color="tab:red", lw=1.6)),
        ("target", "target", dict(marker="x", color="k", ms=8, mew=2, ls="none"))) if key in drawn]
    entries.append(("anchors", ANCHOR_KW))
    page.fig.legend(handles=_legend_handles(entries), loc="lower center", bbox_to_anchor=(0.5, 0.05 / H),
                    ncol=len(entries), fontsize=9, frameon=False)
    page.text(W / 2, H - 0.3, _plain(title), ha="center", va="center", fontsize=12)
    return page.save(path)


TICK_FS, LABEL_FS = 9, 10  # single maps: tick labels; axis and colour-scale labels [pt]
MAP_TICKS_PER_IN, PANEL_TICKS_PER_IN = 0.75, 0.55  # [in] between ticks, about


def _map_page(robot: Robot, res, norm, legend_rows: int, title_lines: int):
    """A page for one map, with a colour scale when ``norm`` is given: returns the page, the axes,
    its box [in] and view, the colour scale's box, and the grid (xs, ys, dx, dy, extent)."""
    xs, ys, dx, dy, extent, bounds = _grid_setup(robot, res)
    bw, bh = _box(bounds, 4.6)
    view = _view(bounds, bw, bh)
    left = _y_room(view, bh, TICK_FS, LABEL_FS, MAP_TICKS_PER_IN) + 0.1
    right = 0.3 + (0.2 + 0.18 + _cb_room(norm, bh, TICK_FS, LABEL_FS) if norm is not None else 0.0)
    bottom = TICK_LEN + TICK_PAD + 1.2 * TICK_FS / 72 + 1.3 * LABEL_FS / 72 + 0.12
    legend_h = 0.12 + 0.19 * legend_rows if legend_rows else 0.0
    top = 0.22 + 0.19 * title_lines
    W = max(left + bw + right, 6.0)
    H = legend_h + bottom + bh + top
    x_ax = left + 0.5 * (W - left - right - bw)  # centred when the title sets the width
    box = (x_ax, legend_h + bottom, bw, bh)
    page = _Page(W, H)
    ax = page.axes(box)
    cbox = (x_ax + bw + 0.2, legend_h + bottom, 0.18, bh) if norm is not None else None
    return page, ax, box, view, cbox, (xs, ys, dx, dy, extent)


def _frame(page, box, view, tick_fs, fs, per_in, xlabel=True, ylabel=True) -> None:
    ytw = _axis_ticks(page, box, view, tick_fs, per_in)
    _axis_labels(page, box, tick_fs, fs, ytw, xlabel=xlabel, ylabel=ylabel)


@_gc_paused
def reachability_map(robot: Robot, res, path: Path) -> Path:
    """Paper Fig. 6 analogue: reached (black), needs a larger sag bound (red), no Lambda reaches
    it (grey), failed (magenta); the boundary Lambda* = Lambda_max refined along grid lines."""
    st = np.asarray(res.status).astype(str)
    req = np.asarray(res.required_lambda, dtype=float)
    lm = f"{res.settings.lambda_max:g}"
    if req.shape != st.shape:
        req = np.full(st.shape, np.nan)
    finite = np.isfinite(req)
    groups = [
        ((st == "reached"), dict(color="k", marker="o"), f"reached, all Λᵢ ≤ {lm}"),
        ((st == "unreachable") & finite, dict(color="tab:red", marker="o"), f"needs Λₘₐₓ > {lm}"),
        ((st == "unreachable") & ~finite, dict(color="0.6", marker="x"), "unreachable for every Λₘₐₓ"),
        ((st == "failed"), dict(color="m", marker="D"), "solver failed"),
    ]
    groups = [g for g in groups if np.any(g[0])]
    has_boundary = bool(getattr(res, "boundary_segments", None))
    n_entries = len(groups) + 1 + has_boundary
    page, ax, box, view, _, (xs, ys, dx, dy, _) = _map_page(robot, res, None, math.ceil(n_entries / 2), 2)
    _decorate(page, ax, box, robot, res, view)
    if st.ndim == 2 and st.size and st.shape == (ys.size, xs.size):
        X, Y = np.meshgrid(xs, ys)
        # marker size follows the grid spacing: about half a cell, in points
        pts_per_m = 72.0 * box[2] / (view[0][1] - view[0][0])
        ms = float(np.clip(0.45 * min(dx, dy) * pts_per_m, 0.8, 4.0))
        for mask, kw, _label in groups:
            ax.plot(X[mask], Y[mask], ls="none", ms=ms, **kw)
    else:
        groups = []
    if not groups:
        _note(ax, "no targets")
    _frame(page, box, view, TICK_FS, LABEL_FS, MAP_TICKS_PER_IN)
    entries = [(f"{label} ({int(mask.sum())})", dict(kw, ls="none", ms=4.0)) for mask, kw, label in groups]
    entries.append(("anchors", ANCHOR_KW))
    if has_boundary:
        entries.append(("boundary Λ* = Λₘₐₓ", BOUNDARY_KW))
    _legend(page, entries)
    area, frac = float(getattr(res, "area", math.nan)), float(getattr(res, "area_fraction", math.nan))
    ar = f"reachable area {area:.4g} m²" + (f" ({100 * frac:.1f}% of the grid)" if math.isfinite(frac) else
                                            " (the grid has no area)")
    page.text(page.w / 2, page.h - 0.12, f"{_plain(res.scenario)}: reachability at Λₘₐₓ = {lm}\n{ar}",
              ha="center", va="top", fontsize=10)
    return page.save(path)


@_gc_paused
def required_lambda_map(robot: Robot, res, path: Path) -> Path:
    """Heat map of the required sag Lambda* (power-law colour scale), with the boundary."""
    lam = np.asarray(res.required_lambda, dtype=float)
    return _scalar_map(robot, res, lam, path, "required sag Λ* = min over solutions of maxᵢ L₀,ᵢ / lᵢ [-]",
                       f"{_plain(res.scenario)}: required aspect ratio Λ* (blank: no Λ reaches the target)",
                       "no target has a finite Λ*", power=0.35, mark=res.settings.lambda_max)


@_gc_paused
def sag_error_map(robot: Robot, res, path: Path) -> Path:
    """Heat map of the position error of straight-cable lengths (what ignoring sag costs) [m]."""
    err = np.asarray(res.sag_error, dtype=float)
    return _scalar_map(robot, res, err, path, "position error of straight-cable lengths [m]",
                       f"{_plain(res.scenario)}: where straight-cable lengths miss the target "
                       f"(blank: no straight-cable answer)", "no target has a straight-cable answer", power=0.5)


def _scalar_map(robot: Robot, res, z, path: Path, label: str, title: str, empty: str, power: float,
                mark: float | None = None) -> Path:
    """One scalar field over the grid (power-law colour scale), with anchors and boundary."""
    xs, ys = np.asarray(res.grid.xs).ravel(), np.asarray(res.grid.ys).ravel()
    rng = _range(z) if _grid_shaped(z, ys, xs) else None
    # a power norm spreads the colours over the many targets close to the field's minimum
    norm = _norm(*rng, power=power) if rng is not None else None
    page, ax, box, view, cbox, (xs, ys, dx, dy, extent) = _map_page(robot, res, norm, 1, 1)
    _decorate(page, ax, box, robot, res, view)
    if norm is not None:
        _image(ax, z, extent, "viridis", norm)
        _colorbar(page, cbox, "viridis", norm, label, TICK_FS, LABEL_FS, mark=mark)
    else:
        _note(ax, empty)
    _frame(page, box, view, TICK_FS, LABEL_FS, MAP_TICKS_PER_IN)
    entries = [("anchors", ANCHOR_KW)]
    if getattr(res, "boundary_segments", None):
        entries.append(("boundary Λ* = Λₘₐₓ", BOUNDARY_KW))
    _legend(page, entries)
    page.text(page.w / 2, page.h - 0.12, title, ha="center", va="top", fontsize=10)
    return page.save(path)


@_gc_paused
def cable_maps(robot: Robot, res, quantity: str, label: str, path: Path, title: str) -> Path:
    """One panel per cable: a per-cable quantity over the reached targets (Figs. 3/5 analogues)."""
    n = robot.n
    cols = min(n, 4)
    rows = math.ceil(n / cols)
    data = np.asarray(getattr(res, quantity), dtype=float)
    xs, ys, dx, dy, extent, bounds = _grid_setup(robot, res)
    ok = data.ndim == 3 and _grid_shaped(data, ys, xs) and data.shape[2] >= n
    ranges = [_range(data[:, :, i]) if ok else None for i in range(n)]
    norms = [None if r is None else _norm(*r) for r in ranges]
    tfs, fs = 8, 9  # tick labels; axis, colour-scale and panel labels [pt]
    bw, bh = _box(bounds, 2.9)
    view = _view(bounds, bw, bh)
    left = _y_room(view, bh, tfs, fs, PANEL_TICKS_PER_IN)
    cb_gap, cb_w = 0.12, 0.14
    cb_room = max([_cb_room(nm, bh, tfs, fs) for nm in norms if nm is not None], default=0.0)
    cell_w = left + bw + cb_gap + cb_w + cb_room + 0.12
    bottom, head, top = TICK_LEN + TICK_PAD + 1.2 * tfs / 72 + 1.3 * fs / 72 + 0.08, 0.28, 0.42
    cell_h = bottom + bh + head
    W, H = cols * cell_w + 0.1, rows * cell_h + top
    page = _Page(W, H)
    for i in range(n):
        r, c = divmod(i, cols)
        box = (0.1 + c * cell_w + left, (rows - 1 - r) * cell_h + bottom, bw, bh)
        ax = page.axes(box)
        _decorate(page, ax, box, robot, res, view)
        if norms[i] is not None:
            _image(ax, data[:, :, i], extent, "plasma", norms[i])
            _colorbar(page, (box[0] + bw + cb_gap, box[1], cb_w, bh), "plasma", norms[i], _plain(label), tfs, fs)
        else:
            _note(ax, "no reached target")
        _frame(page, box, view, tfs, fs, PANEL_TICKS_PER_IN, xlabel=r == rows - 1 or i + cols >= n, ylabel=c == 0)
        page.text(box[0] + bw / 2, box[1] + bh + 0.06, f"cable {i + 1}", ha="center", va="bottom", fontsize=9)
    page.text(W / 2, H - 0.1, _plain(title), ha="center", va="top", fontsize=11)
    return page.save(path)


@_gc_paused
def solution_figure(robot: Robot, raw, position, path: Path, title: str) -> Path:
    """One solution at a glance: catenary profiles, chords, anchors, end-effector, and each cable's
    tensions labelled (anchor / end-effector end). ``raw``: (H, V, L0) [N, N, m]."""
    from ..shapes import cable_profiles

    H, V, L0 = (np.asarray(v, dtype=float) for v in raw)
    w = robot.weight_per_length
    ta, te = np.hypot(H, V), np.hypot(H, w * L0 - V)
    W, Hh = 6.4, 5.6
    page = _Page(W, Hh)
    ax = page.axes((0.8, 0.85, W - 1.1, Hh - 1.55), ticks=True)
    a = robot.anchors
    p = np.asarray(position, dtype=float)
    for i, prof in enumerate(cable_profiles(robot, H, V, L0)):
        ax.plot([a[i, 0], p[0]], [a[i, 1], p[1]], ls="--", color="0.6", lw=0.9)
        ax.plot(prof[:, 0], prof[:, 1], color="tab:red", lw=1.6)
        mid = prof[len(prof) // 2]
        ax.annotate(f"{i + 1}: {ta[i]:.4g} / {te[i]:.4g} N", mid, textcoords="offset points", xytext=(4, -10),
                    fontsize=8, color="tab:red")
    ax.plot(*p, "o", color="tab:red", ms=6)
    _robot_axes(ax, robot)
    entries = [("chords", dict(ls="--", color="0.6", lw=0.9)), ("cables (label: T anchor / T end)",
               dict(color="tab:red", lw=1.6)), ("anchors", ANCHOR_KW)]
    page.fig.legend(handles=_legend_handles(entries), loc="lower center", bbox_to_anchor=(0.5, 0.02 / Hh),
                    ncol=len(entries), fontsize=8, frameon=False)
    page.text(W / 2, Hh - 0.3, _plain(title), ha="center", va="center", fontsize=11)
    return page.save(path)


# ---------------------------------------------------------------------------------------------- paths
SPAN_COLORS = {"unreachable": "tab:red", "failed": "m"}


def _cable_color(i: int) -> str:
    return f"C{i % 10}"


def _time_figure(t, curves, spans, path: Path, title: str, ylabel: str, hline=None, marks=(),
                 extra_entries=()) -> Path:
    """Quantities over time [s] in one axes: ``curves`` = (y array, line style dict) pairs (NaN
    breaks a line), ``spans`` = (t0, t1, status) shaded (samples not reached), ``hline`` =
    (value, label) drawn as a dashed line, ``marks`` = times drawn as thin vertical lines (flagged
    steps). A legend below: one entry per cable (``extra_entries`` added), then the shading."""
    t = np.asarray(t, dtype=float).ravel()
    W, Hh = 7.6, 4.6
    page = _Page(W, Hh)
    ax = page.axes((0.95, 1.2, W - 1.25, Hh - 1.75), ticks=True)
    drawn = False
    for y, kw in curves:
        y = np.asarray(y, dtype=float).ravel()
        if y.size == t.size and t.size and np.isfinite(y).any():
            ax.plot(t, y, **kw)
            drawn = True
    for lo, hi, status in spans:
        ax.axvspan(lo, hi if hi > lo else lo + 1e-9, color=SPAN_COLORS.get(status, "0.5"), alpha=0.15, lw=0)
    for x in marks:
        ax.axvline(x, color="k", lw=0.6, ls=":")
    if hline is not None and math.isfinite(hline[0]):
        ax.axhline(hline[0], color="tab:orange", lw=1.4, ls="--")
    if t.size:
        ax.set_xlim(float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)
    if not drawn:
        _note(ax, "no reached sample" if t.size else "no samples")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(_plain(ylabel))
    ax.grid(alpha=0.3)
    entries = list(extra_entries)
    if hline is not None and math.isfinite(hline[0]):
        entries.append((_plain(hline[1]), dict(color="tab:orange", lw=1.4, ls="--")))
    for status in sorted({s for _, _, s in spans}):
        entries.append((f"{status}", dict(color=SPAN_COLORS.get(status, "0.5"), lw=7, alpha=0.3)))
    if len(marks):
        entries.append(("flagged step (branch jump?)", dict(color="k", lw=0.6, ls=":")))
    if entries:
        page.fig.legend(handles=_legend_handles(entries), loc="lower center", bbox_to_anchor=(0.5, 0.02 / Hh),
                        ncol=min(len(entries), 6), fontsize=8, frameon=False)
    page.text(W / 2, Hh - 0.25, _plain(title), ha="center", va="center", fontsize=11)
    return page.save(path)


def _per_cable(y) -> list[np.ndarray]:
    y = np.asarray(y, dtype=float)
    if y.ndim != 2:
        return []
    return [y[:, i] for i in range(y.shape[1])]


def _cable_entries(n: int, **kw) -> list:
    return [(f"cable {i + 1}", dict(color=_cable_color(i), lw=1.5, **kw)) for i in range(n)]


@_gc_paused
def path_lengths_figure(t, L0, spans, path: Path, title: str) -> Path:
    """Unstretched lengths L0_i(t) [m] along a path, one line per cable; stretches not reached shaded."""
    cols = _per_cable(L0)
    return _time_figure(t, [(y, dict(color=_cable_color(i), lw=1.5)) for i, y in enumerate(cols)], spans, path,
                        f"{title}: unstretched lengths L0_i(t)", "L0_i [m]", extra_entries=_cable_entries(len(cols)))


@_gc_paused
def path_rates_figure(t, rate, spans, path: Path, title: str, flagged=()) -> Path:
    """Winch rates dL0_i/dt(t) [m/s] (exact); flagged steps marked."""
    cols = _per_cable(rate)
    return _time_figure(t, [(y, dict(color=_cable_color(i), lw=1.5)) for i, y in enumerate(cols)], spans, path,
                        f"{title}: winch rates dL0_i/dt", "dL0_i/dt [m/s]", marks=list(flagged),
                        extra_entries=_cable_entries(len(cols)))


@_gc_paused
def path_tensions_figure(t, tension_end, tension_anchor, spans, path: Path, title: str) -> Path:
    """Tensions at the end-effector (solid) and at the anchor (dashed) of each cable [N]."""
    te, ta = _per_cable(tension_end), _per_cable(tension_anchor)
    curves = [(y, dict(color=_cable_color(i), lw=1.5)) for i, y in enumerate(te)]
    curves += [(y, dict(color=_cable_color(i), lw=1.2, ls="--")) for i, y in enumerate(ta)]
    extra = _cable_entries(len(te)) + [("end-effector end", dict(color="0.3", lw=1.5)),
                                       ("anchor end", dict(color="0.3", lw=1.2, ls="--"))]
    return _time_figure(t, curves, spans, path, f"{title}: cable tensions", "tension [N]", extra_entries=extra)


@_gc_paused
def path_lambda_figure(t, lam, lambda_max: float, spans, path: Path, title: str) -> Path:
    """Aspect ratios Lambda_i(t) = L0_i / l_i with the sag bound Lambda_max as a dashed line."""
    cols = _per_cable(lam)
    lm = float(lambda_max)
    return _time_figure(t, [(y, dict(color=_cable_color(i), lw=1.5)) for i, y in enumerate(cols)], spans, path,
                        f"{title}: aspect ratios Λ_i(t)", "Λ_i = L0_i / l_i [-]",
                        hline=(lm, f"Λₘₐₓ = {lm:g}") if math.isfinite(lm) else None,
                        extra_entries=_cable_entries(len(cols)))


@_gc_paused
def path_robot_figure(robot: Robot, positions, reached, configurations, path: Path, title: str) -> Path:
    """The path over the robot: anchors, the sampled path (reached: solid; samples not reached:
    red crosses), its start and end, and the cables at a few samples (``configurations``: (t [s],
    (H, V, L0)) pairs, catenary profiles from ``shapes.cable_profiles``)."""
    from ..shapes import cable_profiles

    p = np.asarray(positions, dtype=float).reshape(-1, 2) if np.size(positions) else np.empty((0, 2))
    ok = np.asarray(reached, dtype=bool).ravel()
    if ok.size != p.shape[0]:
        ok = np.zeros(p.shape[0], dtype=bool)
    W, Hh = 6.8, 6.0
    page = _Page(W, Hh)
    ax = page.axes((0.85, 1.05, W - 1.15, Hh - 1.6), ticks=True)
    shades = ["0.55", "0.45", "0.35", "0.25", "0.15"]
    for j, (tk, raw) in enumerate(configurations):
        H, V, L0 = (np.asarray(v, dtype=float) for v in raw)
        if not (np.all(np.isfinite(H)) and np.all(np.isfinite(L0))):
            continue
        profs = cable_profiles(robot, H, V, L0)
        col = shades[j % len(shades)]
        for prof in profs:
            ax.plot(prof[:, 0], prof[:, 1], color=col, lw=1.0)
        end = profs[0][-1]
        ax.plot(*end, "o", color=col, ms=4)
        ax.annotate(f"t = {tk:.3g} s", end, textcoords="offset points", xytext=(5, -10), fontsize=7, color=col)
    if p.shape[0]:
        good = np.where(ok[:, None], p, np.nan)
        ax.plot(good[:, 0], good[:, 1], color="tab:blue", lw=2.0)
        if (~ok).any():
            ax.plot(p[~ok, 0], p[~ok, 1], "x", color="tab:red", ms=4, mew=1.0)
        ax.plot(*p[0], "o", color="tab:green", ms=7, mfc="none", mew=1.8)
        ax.plot(*p[-1], "s", color="tab:green", ms=7, mfc="none", mew=1.8)
    else:
        _note(ax, "no samples")
    _robot_axes(ax, robot)
    entries = [("path (reached)", dict(color="tab:blue", lw=2.0))]
    if p.shape[0] and (~ok).any():
        entries.append(("not reached", dict(marker="x", color="tab:red", ms=5, ls="none")))
    entries += [("start", dict(marker="o", color="tab:green", mfc="none", ms=7, ls="none")),
                ("end", dict(marker="s", color="tab:green", mfc="none", ms=7, ls="none")),
                ("cables at samples", dict(color="0.4", lw=1.0)), ("anchors", ANCHOR_KW)]
    page.fig.legend(handles=_legend_handles(entries), loc="lower center", bbox_to_anchor=(0.5, 0.02 / Hh),
                    ncol=min(len(entries), 3), fontsize=8, frameon=False)
    page.text(W / 2, Hh - 0.3, _plain(title), ha="center", va="center", fontsize=10)
    return page.save(path)
