"""Labels beside lines (``plots``): each text placed near its own curve where its box crosses no
line, marker or text already on the axes (2-D axes), for the tension labels of solution figures."""
from __future__ import annotations

import numpy as np

FRACTIONS = (0.5, 0.38, 0.62, 0.26, 0.74, 0.15, 0.85, 0.07, 0.93)  # where along its curve a label may sit
GAPS = (4.0, 10.0, 20.0, 32.0, 48.0)  # [px] between the curve and the label's box
PAD = 4.0  # [px] kept clear around a label's box


def box_hits(a: np.ndarray, b: np.ndarray, box) -> np.ndarray:
    """Which segments a-b ((k, 2) display coordinates each) cross the rectangle box = (x0, y0, x1,
    y1), an end inside included (Liang-Barsky clipping)."""
    a, b = np.asarray(a, float).reshape(-1, 2), np.asarray(b, float).reshape(-1, 2)
    d = b - a
    t0, t1 = np.zeros(len(a)), np.ones(len(a))
    for k, (lo, hi) in enumerate(((box[0], box[2]), (box[1], box[3]))):
        p = d[:, k]
        flat = p == 0
        with np.errstate(divide="ignore", invalid="ignore"):
            ta, tb = (lo - a[:, k]) / p, (hi - a[:, k]) / p
        inside = (a[:, k] >= lo) & (a[:, k] <= hi)
        tmin = np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(ta, tb))
        tmax = np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(ta, tb))
        t0, t1 = np.maximum(t0, tmin), np.minimum(t1, tmax)
    return t0 <= t1


def _segments(ax) -> tuple[np.ndarray, np.ndarray]:
    """The axes' lines as display segments, its markers (lines' and scatters') as points."""
    a, b = [np.empty((0, 2))], [np.empty((0, 2))]
    for line in ax.get_lines():
        xy = ax.transData.transform(np.asarray(line.get_xydata(), float))
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if line.get_linestyle() not in ("None", "none", "", " ") and len(xy) > 1:
            a.append(xy[:-1])
            b.append(xy[1:])
        if line.get_marker() not in (None, "None", "none", "", " "):
            a.append(xy)
            b.append(xy)
    for coll in ax.collections:
        off = coll.get_offsets()
        if len(off):
            xy = ax.transData.transform(np.asarray(off, float))
            a.append(xy)
            b.append(xy)
    return np.vstack(a), np.vstack(b)


def _distance(box, P: np.ndarray) -> float:
    """From the rectangle box = (x0, y0, x1, y1) to the polyline P (display coordinates), measured
    from 16 points around the rectangle."""
    u = np.linspace(0.0, 1.0, 5)
    x0, y0, x1, y1 = box
    edge = np.vstack([np.c_[x0 + u * (x1 - x0), np.full(5, y0)], np.c_[x0 + u * (x1 - x0), np.full(5, y1)],
                      np.c_[np.full(3, x0), y0 + u[1:4] * (y1 - y0)], np.c_[np.full(3, x1), y0 + u[1:4] * (y1 - y0)]])
    if len(P) < 2:
        return float(np.min(np.hypot(*(edge - P[0]).T)))
    a, d = P[:-1], np.diff(P, axis=0)
    rel = edge[:, None, :] - a[None]
    t = np.clip(np.einsum("kij,ij->ki", rel, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-12), 0.0, 1.0)
    return float(np.min(np.hypot(*(rel - t[..., None] * d[None]).transpose(2, 0, 1))))


def _spots(P: np.ndarray):
    """(point, unit directions) where a label of the curve P may sit: either side of it at
    ``FRACTIONS`` of its length, then beyond its first point (a cable's anchor) along it."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(P, axis=0).T))])
    for f in FRACTIONS:
        k = int(np.clip(np.searchsorted(s, f * s[-1]), 1, len(P) - 1))
        tan = P[k] - P[k - 1]
        nrm = np.array([-tan[1], tan[0]]) / max(float(np.hypot(*tan)), 1e-12)
        at = P[k - 1] + (f * s[-1] - s[k - 1]) / max(s[k] - s[k - 1], 1e-12) * tan
        yield at, (nrm, -nrm)
    tan = P[min(1, len(P) - 1)] - P[0]
    yield P[0], (-tan / max(float(np.hypot(*tan)), 1e-12),)


def _overlap(p, q) -> bool:
    return not (p[2] < q[0] or q[2] < p[0] or p[3] < q[1] or q[3] < p[1])


def place_labels(ax, items, **text_kw) -> list:
    """Annotate ``items`` ((curve (k, 2) data coordinates, text) pairs) beside their curves: the
    first spot (along the curve from its middle, either side, nearest first) whose box is inside
    the axes, nearer its own curve than any other of ``items`` and clear of every line and marker
    on the axes, of their texts and of the labels placed before; the least crowded spot where none
    is clear. Returns the annotations. Call after everything else is drawn on ``ax`` (the limits
    are fixed here)."""
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    ax.autoscale_view()
    ax.apply_aspect()
    a, b = _segments(ax)
    frame = ax.get_window_extent(renderer)
    taken = [t.get_window_extent(renderer).extents for t in ax.texts]
    px = 72.0 / fig.dpi
    curves = [ax.transData.transform(np.asarray(c, float)) for c, _ in items]
    out = []
    for j, (curve, text) in enumerate(items):
        t = ax.annotate(text, (0.0, 0.0), textcoords="offset points", xytext=(0.0, 0.0), ha="center", va="center",
                        annotation_clip=False, **text_kw)
        t.xy = tuple(np.asarray(curve, float)[len(curve) // 2])
        e = t.get_window_extent(renderer)
        hw, hh = 0.5 * e.width + PAD, 0.5 * e.height + PAD
        P = curves[j]
        best = None
        for at, directions in _spots(P):
            for gap, direction in ((g, d) for g in GAPS for d in directions):
                reach = abs(direction[0]) * hw + abs(direction[1]) * hh  # the box's centre to its side, along it
                c = at + (reach + gap) * direction
                box = (c[0] - hw, c[1] - hh, c[0] + hw, c[1] + hh)
                out_of_frame = not (frame.x0 <= box[0] and box[2] <= frame.x1 and
                                    frame.y0 <= box[1] and box[3] <= frame.y1)
                own = _distance(box, P)  # a label nearer another curve than its own would name the wrong one
                other = sum(_distance(box, Q) < own for i, Q in enumerate(curves) if i != j)
                bad = (int(box_hits(a, b, box).sum()) + sum(_overlap(box, q) for q in taken) + 100 * out_of_frame
                       + 10 * other)
                if best is None or bad < best[0]:
                    best = (bad, at, c - at, box)
                if bad == 0:
                    break
            if best[0] == 0:
                break
        _, at, off, box = best
        t.xy = tuple(ax.transData.inverted().transform(at))
        t.set_position(tuple(off * px))
        taken.append(box)
        out.append(t)
    return out
