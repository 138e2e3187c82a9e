"""Warnings for answers that hold in the model but not for a real cable: the direct problem has
no bounds (any lengths give an equilibrium of elastic catenaries), so a DK answer can stretch a
cable far beyond its elastic range or pull beyond its tension cap. The strain limit is the
scenario's ``inverse.max_strain`` (default 1 %, the inverse problem's default tension cap
max_strain * EA); the caps are the cables' ``max_tension``."""
from __future__ import annotations

import math
import sys


def cable_warnings(robot, cables, max_strain: float) -> list[str]:
    """One text per cable beyond the strain limit or its max_tension (cables numbered from 1)."""
    out = []
    for i, (c, spec) in enumerate(zip(cables, robot.cables), 1):
        top = max(c.tension_end, c.tension_anchor)
        strain = top / float(robot.EA[i - 1])
        why = []
        if strain > max_strain:
            why.append(f"strain {_pct(strain)} (EA = {float(robot.EA[i - 1]):.5g} N), beyond the elastic limit "
                       f"inverse.max_strain = {_pct(max_strain)}")
        cap = spec.max_tension
        if cap is not None and math.isfinite(cap) and top > cap * (1 + 1e-9):
            why.append(f"above its max_tension {cap:.5g} N")
        if why:
            out.append(f"cable {i} pulls {top:.5g} N: " + ", and ".join(why))
    return out


def _pct(strain: float) -> str:
    return f"{100 * strain:.3g} %"


def warn(warnings: list[str]) -> None:
    """The one stderr line of a solution's warnings (nothing for none)."""
    if warnings:
        print("cdpm-nlp: warning: " + "; ".join(warnings) + ": an equilibrium of the model, not of a real cable "
              "(check the lengths)", file=sys.stderr)
