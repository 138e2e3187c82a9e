"""Configuration and path figures (``plots``): cable shapes of solutions, one solution at a glance,
and the time histories of a path with the path drawn over the robot."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cdpm_nlp.model.robot import Robot
from cdpm_nlp.plots._labels import place_labels
from cdpm_nlp.plots._layout import ANCHOR_KW, _Page, _gc_paused, _legend_handles, _note, _plain, _robot_axes


@_gc_paused
def configuration_figure(robot: Robot, cases: list[dict], path: Path, title: str) -> Path:
    """Paper Figs. 2/4: per case, DK (blue) and IK (red) cable shapes, chords dashed grey.

    Each case: {"label", "target", "dk": (H, V, L0) or None, "ik": (H, V, L0) or None, "note"}.
    With no cases: the anchors alone, with a note.
    """
    from cdpm_nlp.statics.shapes import cable_profiles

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


@_gc_paused
def solution_figure(robot: Robot, raw, position, path: Path, title: str) -> Path:
    """One solution at a glance: catenary profiles, chords, anchors, end-effector, and each cable's
    tensions labelled (anchor / end-effector end). ``raw``: (H, V, L0) [N, N, m]."""
    from cdpm_nlp.statics.shapes import cable_profiles

    H, V, L0 = (np.asarray(v, dtype=float) for v in raw)
    w = robot.weight_per_length
    ta, te = np.hypot(H, V), np.hypot(H, w * L0 - V)
    W, Hh = 6.4, 5.6
    page = _Page(W, Hh)
    ax = page.axes((0.8, 0.85, W - 1.1, Hh - 1.55), ticks=True)
    a = robot.anchors
    p = np.asarray(position, dtype=float)
    profs = cable_profiles(robot, H, V, L0)
    for i, prof in enumerate(profs):
        ax.plot([a[i, 0], p[0]], [a[i, 1], p[1]], ls="--", color="0.6", lw=0.9)
        ax.plot(prof[:, 0], prof[:, 1], color="tab:red", lw=1.6)
    ax.plot(*p, "o", color="tab:red", ms=6)
    _robot_axes(ax, robot)
    # each cable's tensions beside it, clear of every cable, chord, anchor and label
    place_labels(ax, [(prof, f"{i + 1}: {ta[i]:.4g} / {te[i]:.4g} N") for i, prof in enumerate(profs)],
                 fontsize=8, color="tab:red")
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


BOUND_KW = dict(color="k", lw=1.2, ls="--")  # Lambda_max: not a cable's colour (C1 is orange)


def _time_figure(t, curves, spans, path: Path, title: str, ylabel: str, hline=None, marks=(),
                 extra_entries=(), ylim=None) -> Path:
    """Quantities over time [s] in one axes: ``curves`` = (y array, line style dict) pairs (NaN
    breaks a line), ``spans`` = (t0, t1, status) shaded (samples not reached), ``hline`` =
    (value, label) drawn as a dashed line, ``marks`` = times drawn as thin vertical lines (flagged
    steps), ``ylim`` = the y limits (default: matplotlib's). A legend below: one entry per cable
    (``extra_entries`` added), then the shading."""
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
        ax.axhline(hline[0], **BOUND_KW)
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.ticklabel_format(axis="y", useOffset=False)  # '0.9996', not '-0.0004' and a '+1' above the axis
    if t.size:
        ax.set_xlim(float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)
    if not drawn:
        _note(ax, "no reached sample" if t.size else "no samples")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(_plain(ylabel))
    ax.grid(alpha=0.3)
    entries = list(extra_entries)
    if hline is not None and math.isfinite(hline[0]):
        entries.append((_plain(hline[1]), BOUND_KW))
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


NEAR = 3.0  # Lambda_max is shown when within this many of the cables' ranges of Lambda_i(t)


def lambda_view(lam, lambda_max: float) -> tuple[tuple[float, float] | None, str]:
    """The y limits of ``path_lambda_figure`` and where Lambda_max is: the cables' range of
    Lambda_i(t) with a 10% margin, widened to Lambda_max when it is within ``NEAR`` ranges of
    it, else Lambda_max is noted off the plot ('above' / 'below'; '' when shown or not finite).
    (None, '') without finite data."""
    f = np.asarray(lam, dtype=float)
    f = f[np.isfinite(f)]
    lm = float(lambda_max)
    if f.size == 0:
        return None, ""
    lo, hi = float(f.min()), float(f.max())
    span = max(hi - lo, 1e-6 * max(abs(hi), 1.0))
    where = ""
    if math.isfinite(lm):
        if lm > hi + NEAR * span:
            where = "above"
        elif lm < lo - NEAR * span:
            where = "below"
        else:
            lo, hi = min(lo, lm), max(hi, lm)
            span = max(hi - lo, span)
    return (lo - 0.1 * span, hi + 0.1 * span), where


@_gc_paused
def path_lambda_figure(t, lam, lambda_max: float, spans, path: Path, title: str) -> Path:
    """Aspect ratios Lambda_i(t) = L0_i / l_i, on a y range that shows them (``lambda_view``), with
    the sag bound Lambda_max as a dashed line (in the legend 'off the plot' when far from them)."""
    cols = _per_cable(lam)
    lm = float(lambda_max)
    ylim, where = lambda_view(lam, lm)
    label = f"Λₘₐₓ = {lm:g}" + (f" (off the plot, {where})" if where else "")
    return _time_figure(t, [(y, dict(color=_cable_color(i), lw=1.5)) for i, y in enumerate(cols)], spans, path,
                        f"{title}: aspect ratios Λ_i(t)", "Λ_i = L0_i / l_i [-]",
                        hline=(lm, label) if math.isfinite(lm) else None,
                        extra_entries=_cable_entries(len(cols)), ylim=ylim)


@_gc_paused
def path_robot_figure(robot: Robot, positions, reached, configurations, path: Path, title: str) -> Path:
    """The path over the robot: anchors, the sampled path (reached: solid; samples not reached:
    red crosses), its start and end, and the cables at a few samples (``configurations``: (t [s],
    (H, V, L0)) pairs, catenary profiles from ``statics.shapes.cable_profiles``)."""
    from cdpm_nlp.statics.shapes import cable_profiles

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
