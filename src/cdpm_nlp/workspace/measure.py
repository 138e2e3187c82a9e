"""The reachable volume (area, length) of a grid of verdicts, as an estimate that never exceeds
the grid box, with a bracket from the grid cells (``body_workspace``).

The box is the product of the axes' extents (stop - start) over the axes with more than one
point; an axis of one point adds no extent (start = stop there): a 3-D grid with one z is the
area of that slice [m^2], one with a single y and z a length [m]. A grid of a single point has no
extent and no measure.

- estimate: each grid point weighted by its share of the box, the product over the axes of its
  trapezoid weight (an end point half a spacing, an inner point a spacing), so every point reached
  gives exactly the box and the lower half of an even count of points exactly half of it;
- bracket: the grid cells (boxes between neighbouring grid points), inner = the cells all of
  whose corners are reached, outer = the cells with any corner reached.

inner <= estimate <= outer <= box holds exactly: the trapezoid estimate is each cell's volume
times its share of reached corners.
"""
from __future__ import annotations

from dataclasses import dataclass
from math import prod

import numpy as np

from cdpm_nlp.errors import UsageError

ESTIMATE_MEANS = "grid points weighted by their share of the grid box (trapezoid rule)"
INNER_MEANS = "grid cells (between neighbouring grid points) all of whose corners are reached"
OUTER_MEANS = "grid cells with any corner reached"
ONE_POINT_AXES = "an axis of one point adds no extent: the box is that of the other axes (an area or a length)"
UNITS = {1: "m", 2: "m^2", 3: "m^3"}
UNITS_MD = {1: "m", 2: "m²", 3: "m³"}


@dataclass(frozen=True)
class GridMeasure:
    """The reachable part of a grid box: [unit] of ``dimension`` (axes of more than one point)."""

    dimension: int
    box: float
    estimate: float
    inner: float
    outer: float

    @property
    def fraction(self) -> float:
        """The estimate's share of the box [-] (exact: 1 when every point is reached)."""
        return self.estimate / self.box if self.box > 0 else 0.0

    @property
    def unit(self) -> str:
        return UNITS[self.dimension]

    def to_dict(self) -> dict:
        return {"estimate": self.estimate, "inner": self.inner, "outer": self.outer, "box": self.box,
                "fraction": self.fraction, "unit": self.unit, "dimension": self.dimension,
                "estimate_means": ESTIMATE_MEANS, "inner_means": INNER_MEANS, "outer_means": OUTER_MEANS,
                "one_point_axes": ONE_POINT_AXES}

    def text(self, markdown: bool = False) -> str:
        """The estimate, its share of the box and the bracket: one clause of a summary line (short)
        or a report sentence (``markdown``: says what each number is)."""
        e, box, lo, hi = (_g(v) for v in (self.estimate, self.box, self.inner, self.outer))
        pct = f"{100 * self.fraction:.1f}%"
        if not markdown:
            u = UNITS[self.dimension]
            return f"reachable {e} {u} ({pct} of the {box} {u} grid box, trapezoid estimate; grid cells {lo}..{hi} {u})"
        u = UNITS_MD[self.dimension]
        return (f"reachable {e} {u}, {pct} of the {box} {u} grid box (grid points weighted by their share of the box, "
                f"trapezoid rule; between {lo} {u}, the grid cells all of whose corners are reached, and {hi} {u}, "
                f"those with any corner reached)")


def _g(v: float) -> str:
    """4 significant digits; whole numbers from 1e4 to 1e9 (18000, not 1.8e+04)."""
    return f"{v:.0f}" if 1e4 <= abs(v) < 1e9 else f"{v:.4g}"


def _weights(n: int) -> np.ndarray:
    """Twice an axis' trapezoid weights in spacings (integers: sums are exact): 1, 2, ..., 2, 1; [1] for one point."""
    if n == 1:
        return np.ones(1, dtype=np.int64)
    w = np.full(n, 2, dtype=np.int64)
    w[0] = w[-1] = 1
    return w


def grid_measure(axes, reached) -> GridMeasure | None:
    """The measure of ``reached`` (bool, shape of the grid) on ``axes`` ((start, stop, count) per
    axis [m]); None for a grid of a single point (no extent)."""
    reached = np.asarray(reached, dtype=bool)
    counts = [int(n) for _, _, n in axes]
    if reached.shape != tuple(counts):
        raise UsageError(f"reached: shape {reached.shape}, the grid's {tuple(counts)}")
    keep = [k for k, n in enumerate(counts) if n > 1]
    if not keep:
        return None
    box = float(prod(float(axes[k][1]) - float(axes[k][0]) for k in keep))
    r = reached.reshape([counts[k] for k in keep])  # one-point axes dropped
    w = np.ones((), dtype=np.int64)
    for k in keep:
        w = np.multiply.outer(w, _weights(counts[k]))
    total = prod(2 * (counts[k] - 1) for k in keep)
    share = int(w[r].sum()) / total  # exactly 1 when every point is reached
    inner = outer = r
    for ax in range(r.ndim):  # a cell's corners: both neighbours along every axis
        lo, hi = [slice(None)] * r.ndim, [slice(None)] * r.ndim
        lo[ax], hi[ax] = slice(None, -1), slice(1, None)
        inner = inner[tuple(lo)] & inner[tuple(hi)]
        outer = outer[tuple(lo)] | outer[tuple(hi)]
    cells = prod(counts[k] - 1 for k in keep)
    return GridMeasure(len(keep), box, box * share, box * (int(inner.sum()) / cells), box * (int(outer.sum()) / cells))
