"""Figures of the robot itself, for every kind (planar or spatial, point mass or rigid platform):
the cables' catenary profiles, the platform's outline, one solution with its tensions, the
configurations of a scenario's targets (DK vs IK, paper Figs. 2/4) and a path over the robot.
A planar robot is drawn on 2-D axes at equal scale (the paper's look), a spatial one in a 3-D view."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cdpm_nlp.model.robot import Robot
from cdpm_nlp.plots._labels import place_labels
from cdpm_nlp.plots._layout import ANCHOR_KW, _Page, _gc_paused, _legend_handles, _mpl, _note, _plain
from cdpm_nlp.statics.verify import end_offsets, spatial_end_offsets

CHORD_KW = dict(ls="--", color="0.6", lw=0.9)
PROFILE_POINTS = 120  # points along each drawn cable


# ---------------------------------------------------------------------------------------------- pieces
def cable_arrays(robot: Robot, cables) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(h, V, L0) of a solution's cable states: h the horizontal tension [N] ((n,) signed along x
    planar, (n, 2) vectors spatial), V [N], L0 [m]."""
    h = [c.h for c in cables] if robot.dim == 3 else [c.H for c in cables]
    return (np.asarray(h, dtype=float), np.array([c.V for c in cables], dtype=float),
            np.array([c.L0 for c in cables], dtype=float))


def cable_profiles(robot: Robot, h, V, L0, points: int = PROFILE_POINTS) -> list[np.ndarray]:
    """For each cable, a (points, dim) array of positions [m] from its anchor to its free end: the
    closed form (Eq. 3) at arclengths S in [0, L0]."""
    h, V, L0 = (np.asarray(v, dtype=float) for v in (h, V, L0))
    u = np.linspace(0.0, 1.0, points)
    w, EA, a = robot.weight_per_length, robot.EA, robot.anchors
    out = []
    for i in range(robot.n):
        S = u * L0[i]
        if robot.dim == 3:
            off = spatial_end_offsets(h[i, 0], h[i, 1], V[i], S, w[i], EA[i])
        else:
            off = end_offsets(h.reshape(robot.n, -1)[i, 0], V[i], S, w[i], EA[i])
        out.append(a[i] + off)
    return out


def platform_polygons(robot: Robot, ends: np.ndarray) -> list[np.ndarray]:
    """A rigid platform as closed polygons through its attachment points ``ends`` (n, dim) [m,
    world frame]: one per level of the body frame's vertical coordinate, in order of angle about
    their centre (points at one place drawn once). A point mass: none."""
    if not robot.rigid:
        return []
    b = robot.attachments
    flat = b[:, :2] if robot.dim == 3 else b
    levels = np.round(b[:, -1] / max(robot.size, 1e-12), 3) if robot.dim == 3 else np.zeros(robot.n)
    out = []
    for lv in np.unique(levels):
        idx = np.flatnonzero(levels == lv)
        d = flat[idx] - flat[idx].mean(axis=0)
        order = idx[np.argsort(np.arctan2(d[:, 1], d[:, 0]))]
        _, first = np.unique(np.round(ends[order], 9), axis=0, return_index=True)
        order = order[np.sort(first)]
        out.append(np.vstack([ends[order], ends[order[:1]]]))
    return out


def _ends(profs) -> np.ndarray:
    return np.array([p[-1] for p in profs])


def _axes(page: _Page, robot: Robot, box):
    return page.axes(box, ticks=True, projection="3d" if robot.dim == 3 else None)


def _frame(ax, robot: Robot) -> None:
    """Anchors numbered from 1 and metre axes: at equal scale with a light grid (planar), or a 3-D
    view with z up; the frame of every drawing of the robot."""
    a = robot.anchors
    ax.plot(*a.T, **ANCHOR_KW)
    if robot.dim == 3:
        for i in range(robot.n):
            ax.text(*a[i], f" {i + 1}", fontsize=8)
        for axis, name in zip((ax.xaxis, ax.yaxis, ax.zaxis), "xyz"):
            axis.set_major_locator(_mpl()["MaxNLocator"](nbins=5))  # tick labels apart in the foreshortened view
            axis.set_label_text(f"{name} [m]", fontsize=8)
        ax.tick_params(labelsize=7)
        return
    for i in range(robot.n):
        ax.annotate(f"{i + 1}", a[i], textcoords="offset points", xytext=(4, 5), fontsize=9)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)


def _draw(ax, robot: Robot, profs, color, lw: float = 1.6, ms: float = 5, point=None) -> np.ndarray:
    """Cables along their profiles and the end-effector: a dot at ``point`` (default: where the
    cables end, a point mass's position), a rigid platform's outline. Returns the dot's place."""
    for prof in profs:
        ax.plot(*prof.T, color=color, lw=lw)
    ends = _ends(profs)
    for poly in platform_polygons(robot, ends):
        ax.plot(*poly.T, color=color, lw=lw + 0.8)  # the platform a little bolder than its cables
    at = np.mean(ends, axis=0) if point is None else np.asarray(point, dtype=float)
    ax.plot(*at.reshape(-1, 1), "o", color=color, ms=ms)
    return at


def _chords(ax, robot: Robot, to) -> None:
    """Dashed straight lines from each anchor to ``to`` (one point, or one per cable)."""
    a = robot.anchors
    to = np.broadcast_to(np.asarray(to, dtype=float), a.shape)
    for i in range(robot.n):
        ax.plot(*np.vstack([a[i], to[i]]).T, **CHORD_KW)


def _end_name(robot: Robot) -> str:
    return "platform" if robot.rigid else "end-effector"


def tension_key(robot: Robot) -> str:
    """What a solution figure's cable labels give: both ends' tensions, the anchor's first."""
    return f"cables (label i: tension at the anchor / at the {_end_name(robot)} [N])"


def _legend(page: _Page, entries, ncol: int | None = None, fontsize: float = 8, y: float = 0.02) -> None:
    page.fig.legend(handles=_legend_handles(entries), loc="lower center", bbox_to_anchor=(0.5, y / page.h),
                    ncol=ncol or len(entries), fontsize=fontsize, frameon=False)


# ---------------------------------------------------------------------------------------------- figures
@_gc_paused
def solution_figure(robot: Robot, cables, position, path: Path, title: str) -> Path:
    """One solution (``ik``/``dk --plot``) at a glance: catenary profiles, chords, anchors, the
    end-effector or platform, and each cable's tensions labelled (anchor / end-effector end;
    planar: beside its cable, clear of every cable, chord, anchor and label)."""
    W, Hh = 6.4, 5.6
    page = _Page(W, Hh)
    ax = _axes(page, robot, (0.8, 0.85, W - 1.1, Hh - 1.55))
    h, V, L0 = cable_arrays(robot, cables)
    profs = cable_profiles(robot, h, V, L0)
    _chords(ax, robot, position if not robot.rigid else _ends(profs))
    _draw(ax, robot, profs, "tab:red", ms=6, point=position)
    _frame(ax, robot)
    texts = [f"{i + 1}: {c.tension_anchor:.4g} / {c.tension_end:.4g} N" for i, c in enumerate(cables)]
    if robot.dim == 2:
        place_labels(ax, list(zip(profs, texts)), fontsize=8, color="tab:red")
    else:
        for prof, t in zip(profs, texts):
            ax.text(*prof[len(prof) // 3], t, fontsize=7, color="tab:red")
    _legend(page, [("chords", CHORD_KW), (tension_key(robot), dict(color="tab:red", lw=1.6)), ("anchors", ANCHOR_KW)],
            fontsize=7.5)
    page.text(W / 2, Hh - 0.3, _plain(title), ha="center", va="center", fontsize=11)
    return page.save(path)


@_gc_paused
def configuration_figure(robot: Robot, cases: list[dict], path: Path, title: str) -> Path:
    """Paper Figs. 2/4: one panel per case, DK (blue) and IK (red) cables along their catenary
    profiles, chords to the target dashed grey (a rigid platform's: to its attachment points).

    Each case: {"label", "target" (position [m]), "dk": cable states or None, "ik": cable states or
    None, "note"}. With no cases: the anchors alone, with a note.
    """
    cases = list(cases)
    k = len(cases)
    cols = min(max(k, 1), 2)
    rows = max(1, math.ceil(k / cols))
    bw, bh = 4.4, 3.7  # panel box [in]
    left, gap_x, bottom, legend_h, head, gap_y = 0.75, 0.85, 0.5, 0.35, 0.55, 0.95
    W = left + cols * bw + (cols - 1) * gap_x + 0.3
    H = legend_h + bottom + rows * bh + (rows - 1) * gap_y + 0.5 + head
    page = _Page(W, H)
    drawn = set()
    for j in range(max(k, 1)):
        r, c = divmod(j, cols)
        ax = _axes(page, robot, (left + c * (bw + gap_x), legend_h + bottom + (rows - 1 - r) * (bh + gap_y), bw, bh))
        case = cases[j] if k else None
        if case is None:
            _note(ax, "no targets in the scenario")
            _frame(ax, robot)
            continue
        t = np.asarray(case["target"], dtype=float)
        sols = {key: cable_profiles(robot, *cable_arrays(robot, case[key])) for key in ("dk", "ik")
                if case.get(key) is not None}
        to = t if not robot.rigid or not sols else _ends(sols.get("ik", sols.get("dk")))
        if np.all(np.isfinite(to)):
            _chords(ax, robot, to)
            drawn.add("chords")
        for key, color in (("dk", "tab:blue"), ("ik", "tab:red")):
            if key in sols:
                _draw(ax, robot, sols[key], color)
                drawn.add(key)
        if np.all(np.isfinite(t)):
            ax.plot(*t.reshape(-1, 1), "x", color="k", ms=8, mew=2)
            drawn.add("target")
        note = case.get("note")
        where = ", ".join(f"{v:g}" for v in t)
        ax.set_title(f"case ({_plain(case.get('label', j + 1))}): target ({where}) m"
                     + (f"\n{_plain(note)}" if note else ""), fontsize=10 if robot.dim == 2 else 9)
        _frame(ax, robot)
    entries = [(lab, kw) for key, lab, kw in (
        ("chords", "chords lᵢ", CHORD_KW),
        ("dk", "direct (DK)", dict(color="tab:blue", lw=1.6)),
        ("ik", "inverse (IK)", dict(color="tab:red", lw=1.6)),
        ("target", "target", dict(marker="x", color="k", ms=8, mew=2, ls="none"))) if key in drawn]
    entries.append(("anchors", ANCHOR_KW))
    _legend(page, entries, fontsize=9, y=0.05)
    page.text(W / 2, H - 0.3, _plain(title), ha="center", va="center", fontsize=12)
    return page.save(path)


@_gc_paused
def path_robot_figure(robot: Robot, positions, reached, configurations, path: Path, title: str) -> Path:
    """The path over the robot: anchors, the sampled path (reached: solid; samples not reached:
    red crosses), its start and end, and the cables (and platform) at a few samples
    (``configurations``: (t [s], (h, V, L0)) pairs, see ``cable_arrays``)."""
    d = robot.dim
    p = np.asarray(positions, dtype=float).reshape(-1, d) if np.size(positions) else np.empty((0, d))
    ok = np.asarray(reached, dtype=bool).ravel()
    if ok.size != p.shape[0]:
        ok = np.zeros(p.shape[0], dtype=bool)
    W, Hh = 6.8, 6.0
    page = _Page(W, Hh)
    ax = _axes(page, robot, (0.85, 1.05, W - 1.15, Hh - 1.6))
    shades = ["0.55", "0.45", "0.35", "0.25", "0.15"]
    for j, (tk, raw) in enumerate(configurations):
        h, V, L0 = (np.asarray(v, dtype=float) for v in raw)
        if not (np.all(np.isfinite(h)) and np.all(np.isfinite(L0))):
            continue
        col = shades[j % len(shades)]
        profs = cable_profiles(robot, h, V, L0)
        at = _draw(ax, robot, profs, col, lw=1.0, ms=4, point=None if robot.rigid else profs[0][-1])
        if d == 3:
            ax.text(*at, f" t = {tk:.3g} s", fontsize=7, color=col)
        else:  # below the end-effector, or right of and below a platform's outline
            ends = _ends(profs)
            at = (ends[:, 0].max(), ends[:, 1].min()) if robot.rigid else at
            ax.annotate(f"t = {tk:.3g} s", at, textcoords="offset points", xytext=(5, -10), fontsize=7, color=col)
    if p.shape[0]:
        good = np.where(ok[:, None], p, np.nan)
        ax.plot(*good.T, color="tab:blue", lw=2.0)
        if (~ok).any():
            ax.plot(*p[~ok].T, "x", color="tab:red", ms=4, mew=1.0)
        ax.plot(*p[:1].T, "o", color="tab:green", ms=7, mfc="none", mew=1.8)
        ax.plot(*p[-1:].T, "s", color="tab:green", ms=7, mfc="none", mew=1.8)
    else:
        _note(ax, "no samples")
    _frame(ax, robot)
    entries = [("path (reached)", dict(color="tab:blue", lw=2.0))]
    if p.shape[0] and (~ok).any():
        entries.append(("not reached", dict(marker="x", color="tab:red", ms=5, ls="none")))
    entries += [("start", dict(marker="o", color="tab:green", mfc="none", ms=7, ls="none")),
                ("end", dict(marker="s", color="tab:green", mfc="none", ms=7, ls="none")),
                ("cables at samples" + (" and the platform" if robot.rigid else ""), dict(color="0.4", lw=1.0)),
                ("anchors", ANCHOR_KW)]
    _legend(page, entries, ncol=min(len(entries), 3))
    page.text(W / 2, Hh - 0.3, _plain(title), ha="center", va="center", fontsize=10)
    return page.save(path)
