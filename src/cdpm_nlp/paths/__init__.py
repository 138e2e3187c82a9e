"""Paths for winch control: ``solve_path(scenario, path)`` for every kind (``any_kind``),
warm-chained along the path with exact rates and a branch check (``follow`` for the planar point
mass, ``pose`` for the others)."""
from cdpm_nlp.paths.any_kind import solve_path

__all__ = ["solve_path"]
