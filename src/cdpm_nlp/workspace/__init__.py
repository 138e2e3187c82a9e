"""Workspace reachability: ``sweep(scenario, grid=None, ...)`` for every kind
(``any_kind``); the planar sweep with its refined boundary (``grid_sweep``, ``edge``, ``track``; below
them the point solve ``grid_point``, the result ``grid_result``, the per-thread solvers ``grid_solvers``),
the pose sweep (``pose_sweep``), volumes and areas (``measure``), and where the tasks of both run
(``executors``: the process pool ``pool`` or a Dask cluster)."""
from cdpm_nlp.workspace.any_kind import sweep

__all__ = ["sweep"]
