"""The time histories of a path (``plots``), for every robot kind: unstretched lengths, winch
rates, tensions at both ends and aspect ratios per cable over time, stretches not reached shaded."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cdpm_nlp.plots._layout import _Page, _gc_paused, _legend_handles, _note, _plain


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
