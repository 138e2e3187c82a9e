"""Layout pieces of the figures (``plots``): matplotlib on first use, pages laid out in inches,
ticks, labels, colour scales and legends drawn as plain figure text, PNG writing."""
from __future__ import annotations

import gc
import io
import math
import threading
from functools import wraps
from pathlib import Path

import numpy as np

from cdpm_nlp.io import atomic_write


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
        from matplotlib.colors import LogNorm, Normalize, PowerNorm
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D
        from matplotlib.ticker import MaxNLocator

        _MPL.update(Figure=Figure, Canvas=FigureCanvasAgg, LineCollection=LineCollection, Line2D=Line2D,
                    Normalize=Normalize, PowerNorm=PowerNorm, LogNorm=LogNorm, MaxNLocator=MaxNLocator)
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


def pose_number(v: float, step: float = 1e-6) -> str:
    """A pose coordinate [m or deg] for a title: rounded to ``step`` (1e-6: a micrometre, far finer
    than a figure shows, far coarser than the solver's 1e-9 m), trailing zeros dropped, so
    0.00210695884 -> '0.002107' and 5.0e-13 -> '0'."""
    v = float(v)
    if not math.isfinite(v):
        return str(v)
    dec = max(0, -math.floor(math.log10(step)))
    s = f"{round(v / step) * step:.{dec}f}"
    s = s.rstrip("0").rstrip(".") if "." in s else s
    return "0" if s in ("-0", "") else s


def pose_label(position, angles_deg=None) -> str:
    """'x = 2, y = 0.002107 m, theta = 0 deg' (planar; spatial: x, y, z and roll, pitch, yaw) with
    ``pose_number``: what a figure's title says of a pose."""
    pos = ", ".join(f"{a} = {pose_number(v)}" for a, v in zip("xyz", position)) + " m"
    if angles_deg is None or not len(angles_deg):
        return pos
    names = ("theta",) if len(angles_deg) == 1 else ("roll", "pitch", "yaw")
    return pos + ", " + ", ".join(f"{n} = {pose_number(a)}" for n, a in zip(names, angles_deg)) + " deg"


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

    def axes(self, box, ticks: bool = False, projection: str | None = None):
        """Axes in ``box``; without matplotlib's ticks unless ``ticks``; ``projection='3d'``: a 3-D view."""
        l, b, w, h = box
        kw = {} if projection is None else {"projection": projection}
        ax = self.fig.add_axes((l / self.w, b / self.h, w / self.w, h / self.h), **kw)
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


def _note(ax, text: str) -> None:
    (ax.text2D if ax.name == "3d" else ax.text)(0.5, 0.3, text, transform=ax.transAxes, ha="center", va="center", fontsize=9, color="0.3",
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


def _norm(lo: float, hi: float, power: float | None = None, log: bool = False):
    """The colour scale of [lo, hi]: logarithmic (``log``, when lo > 0 and the values span a
    decade or more), a power law (``power``, lo > 0), else linear."""
    m = _mpl()
    if log and lo > 0 and hi >= 10 * lo:
        return m["LogNorm"](vmin=lo, vmax=hi)
    return m["PowerNorm"](gamma=power, vmin=lo, vmax=hi) if power and lo > 0 else m["Normalize"](vmin=lo, vmax=hi)


def log_ticks(lo: float, hi: float, most: int = 9) -> np.ndarray:
    """Ticks of a logarithmic scale over [lo, hi] (0 < lo < hi): 1, 2, 5 times the powers of ten
    (1 and 3 when those are more than ``most``, decades when those are too)."""
    for mantissas in ((1, 2, 5), (1, 3), (1,)):
        v = np.array([m * 10.0 ** k for k in range(math.floor(math.log10(lo)), math.ceil(math.log10(hi)) + 1)
                      for m in mantissas])
        v = v[(v >= lo * (1 - 1e-9)) & (v <= hi * (1 + 1e-9))]
        if v.size <= most:
            return v
    return v[:: math.ceil(v.size / most)]


def _cb_values(norm, h: float):
    if isinstance(norm, _mpl()["LogNorm"]):
        v = log_ticks(norm.vmin, norm.vmax, max(3, int(h / 0.3)))
        return v, [f"{x:g}" for x in v]
    v = _tick_values(norm.vmin, norm.vmax, max(3, int(h / 0.35)))
    return v, _tick_labels(v)


def _cb_label(label: str, h: float, fs: float) -> str:
    """A colour scale's label, broken in two lines at the space nearest its middle when longer than
    the scale's height ``h`` [in] (``_text_w`` counts a letter as wide as a digit: about 15% more
    than a label of words measures)."""
    if 0.85 * _text_w(label, fs) <= h or " " not in label:
        return label
    mid = len(label) / 2
    k = min((i for i, c in enumerate(label) if c == " "), key=lambda i: abs(i - mid))
    return label[:k] + "\n" + label[k + 1:]


def _cb_room(norm, h: float, tick_fs: float, fs: float, label: str = "") -> float:
    """Room [in] right of a colorbar for its tick labels and label (``label``: counts its lines)."""
    _, labels = _cb_values(norm, h)
    lines = _cb_label(label, h, fs).count("\n") + 1
    return (TICK_LEN + TICK_PAD + max((_text_w(s, tick_fs) for s in labels), default=0.0) + 0.08
            + 1.2 * fs / 72 * lines)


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
    page.text(l + w + TICK_LEN + TICK_PAD + tw + 0.08, b + h / 2, _cb_label(label, h, fs), rotation=90, ha="left",
              va="center", multialignment="center", fontsize=fs)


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
