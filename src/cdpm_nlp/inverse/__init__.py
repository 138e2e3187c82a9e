"""Sag-bounded inverse kinematics: ``InverseSolver(robot, settings).solve(position,
orientation=None)`` for every kind (``solver``). Strategies: the planar point mass's local solves,
global scan of the solution family and proofs (``scan*``, ``family``, ``proofs``); the pose
formulation's multistart solves, answers, proofs and certificates (``pose*``); the exact rates
dL0/dt along a path (``rates``, ``pose_rates``)."""
from cdpm_nlp.inverse.solver import InverseSolver

__all__ = ["InverseSolver"]
