"""Figures (the only module that imports matplotlib)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .io import atomic_write  # noqa: E402
from .shapes import cable_profiles  # noqa: E402
from .robot import Robot  # noqa: E402


def _save(fig, path: Path) -> Path:
    def writer(tmp: Path) -> None:
        fig.savefig(tmp, format="png", dpi=130, bbox_inches="tight")

    try:
        return atomic_write(path, writer)
    finally:
        plt.close(fig)


def configuration_figure(robot: Robot, cases: list[dict], path: Path, title: str) -> Path:
    """Paper Figs. 2/4: per case, DK (blue) and IK (red) cable shapes, chords dashed grey.

    Each case: {"label", "target", "dk": (H, V, L0) or None, "ik": (H, V, L0) or None, "note"}.
    """
    k = len(cases)
    cols = min(k, 2)
    rows = int(np.ceil(k / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 4.6 * rows), squeeze=False)
    a = robot.anchors
    for ax, case in zip(axes.ravel(), cases):
        t = np.asarray(case["target"])
        for i in range(robot.n):
            ax.plot([a[i, 0], t[0]], [a[i, 1], t[1]], ls="--", color="0.6", lw=0.9,
                    label="chords $l_i$" if i == 0 else None)
        for key, color, label in (("dk", "tab:blue", "direct (DK)"), ("ik", "tab:red", "inverse (IK)")):
            sol = case.get(key)
            if sol is None:
                continue
            for i, prof in enumerate(cable_profiles(robot, *sol)):
                ax.plot(prof[:, 0], prof[:, 1], color=color, lw=1.6, label=label if i == 0 else None)
            end = cable_profiles(robot, *sol, points=2)
            p = np.mean([e[-1] for e in end], axis=0)
            ax.plot(*p, "o", color=color, ms=5)
        ax.plot(*t, "x", color="k", ms=8, mew=2, label="target")
        ax.plot(a[:, 0], a[:, 1], "s", color="k", ms=6, label="anchors")
        for i in range(robot.n):
            ax.annotate(f"{i + 1}", a[i], textcoords="offset points", xytext=(4, 5), fontsize=9)
        ax.set_title(f"case ({case['label']}): target ({t[0]:g}, {t[1]:g}) m" + (f"\n{case['note']}" if case.get("note") else ""),
                     fontsize=10)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    for ax in axes.ravel()[k:]:
        ax.set_visible(False)
    fig.suptitle(title)
    return _save(fig, path)


def _grid_axes(ax, robot: Robot, xs, ys, boundary=None, legend=True):
    a = robot.anchors
    ax.plot(a[:, 0], a[:, 1], "s", color="k", ms=6, label="anchors", zorder=5)
    for i in range(robot.n):
        ax.annotate(f"{i + 1}", a[i], textcoords="offset points", xytext=(4, 4), fontsize=8)
    if boundary:
        from matplotlib.collections import LineCollection

        ax.add_collection(LineCollection(boundary, colors="tab:orange", linewidths=1.8, zorder=4,
                                         label=r"boundary $\Lambda^*=\Lambda_{max}$"))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="box")
    pad = 0.05 * max(xs[-1] - xs[0], ys[-1] - ys[0], 1e-9)
    ax.set_xlim(min(xs[0], a[:, 0].min()) - pad, max(xs[-1], a[:, 0].max()) + pad)
    ax.set_ylim(min(ys[0], a[:, 1].min()) - pad, max(ys[-1], a[:, 1].max()) + pad)
    if legend:
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2, framealpha=0.9)


def reachability_map(robot: Robot, res, path: Path) -> Path:
    """Paper Fig. 6 analogue: reached (black), needs a larger sag bound (red), no Lambda reaches
    it (grey), failed (magenta); the boundary Lambda* = Lambda_max refined along grid lines."""
    xs, ys = res.grid.xs, res.grid.ys
    X, Y = np.meshgrid(xs, ys)
    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    st = res.status
    finite = np.isfinite(res.required_lambda)
    groups = [
        ((st == "reached"), "k", "o", rf"reached, all $\Lambda_i \leq {res.settings.lambda_max:g}$"),
        ((st == "unreachable") & finite, "tab:red", "o", rf"needs $\Lambda_{{max}} > {res.settings.lambda_max:g}$"),
        ((st == "unreachable") & ~finite, "0.6", "x", r"unreachable for every $\Lambda_{max}$"),
        ((st == "failed"), "m", "D", "solver failed"),
    ]
    for mask, color, marker, label in groups:
        if np.any(mask):
            ax.plot(X[mask], Y[mask], marker, color=color, ms=2.6, ls="none", label=f"{label} ({int(mask.sum())})")
    _grid_axes(ax, robot, xs, ys, res.boundary_segments)
    ax.set_title(f"{res.scenario}: reachability at $\\Lambda_{{max}}$ = {res.settings.lambda_max:g}\n"
                 f"reachable area {res.area:.4g} m² ({100 * res.area_fraction:.1f}% of the grid)", fontsize=10)
    return _save(fig, path)


def required_lambda_map(robot: Robot, res, path: Path) -> Path:
    """Heat map of the required sag Lambda* (log colour scale), with the boundary."""
    from matplotlib.colors import PowerNorm

    xs, ys = res.grid.xs, res.grid.ys
    fig, ax = plt.subplots(figsize=(6.8, 6.0))
    lam = np.where(np.isfinite(res.required_lambda), res.required_lambda, np.nan)
    if np.any(np.isfinite(lam)):
        lo, hi = float(np.nanmin(lam)), float(np.nanmax(lam))
        hi = max(hi, lo * (1 + 1e-6))
        dx = (xs[1] - xs[0]) if xs.size > 1 else 1.0
        dy = (ys[1] - ys[0]) if ys.size > 1 else 1.0
        extent = (xs[0] - dx / 2, xs[-1] + dx / 2, ys[0] - dy / 2, ys[-1] + dy / 2)
        # a power norm spreads the colours over the many targets with Lambda* close to its minimum
        im = ax.imshow(np.ma.masked_invalid(lam), origin="lower", extent=extent, cmap="viridis",
                       aspect="equal", norm=PowerNorm(gamma=0.35, vmin=lo, vmax=hi), interpolation="nearest")
        cb = fig.colorbar(im, ax=ax, shrink=0.85)
        cb.set_label(r"required sag $\Lambda^* = \min\,\max_i\, L_{0,i}/l_i$ [-]")
        if lo < res.settings.lambda_max < hi:
            cb.ax.axhline(res.settings.lambda_max, color="tab:orange", lw=2)
    _grid_axes(ax, robot, xs, ys, res.boundary_segments)
    ax.set_title(f"{res.scenario}: required aspect ratio $\\Lambda^*$ (blank: no $\\Lambda$ reaches the target)", fontsize=10)
    return _save(fig, path)


def cable_maps(robot: Robot, res, quantity: str, label: str, path: Path, title: str) -> Path:
    """One panel per cable: a per-cable quantity over the reached targets (Figs. 3/5 analogues)."""
    xs, ys = res.grid.xs, res.grid.ys
    n = robot.n
    cols = min(n, 4)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 4.0 * rows), squeeze=False)
    data = getattr(res, quantity)
    dx = (xs[1] - xs[0]) if xs.size > 1 else 1.0
    dy = (ys[1] - ys[0]) if ys.size > 1 else 1.0
    extent = (xs[0] - dx / 2, xs[-1] + dx / 2, ys[0] - dy / 2, ys[-1] + dy / 2)
    for i, ax in enumerate(axes.ravel()):
        if i >= n:
            ax.set_visible(False)
            continue
        z = np.ma.masked_invalid(data[:, :, i])
        im = ax.imshow(z, origin="lower", extent=extent, cmap="plasma", aspect="equal", interpolation="nearest")
        cb = fig.colorbar(im, ax=ax, shrink=0.8)
        cb.set_label(label, fontsize=8)
        _grid_axes(ax, robot, xs, ys, res.boundary_segments, legend=False)
        ax.set_title(f"cable {i + 1}", fontsize=9)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return _save(fig, path)
