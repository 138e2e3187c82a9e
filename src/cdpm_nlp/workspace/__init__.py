"""Workspace reachability: ``sweep(scenario, grid=None, ...)`` for every kind
(``any_kind``); the planar sweep with its refined boundary (``grid_sweep``, ``edge``, ``track``), the
pose sweep (``pose_sweep``), volumes and areas (``measure``) and the process pool (``pool``)."""
from cdpm_nlp.workspace.any_kind import sweep

__all__ = ["sweep"]
