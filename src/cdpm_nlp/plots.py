"""Figures (the only module that imports matplotlib)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .io import atomic_write  # noqa: E402
from .profile import cable_profiles  # noqa: E402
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
