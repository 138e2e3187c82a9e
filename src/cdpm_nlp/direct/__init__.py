"""Direct kinematics: ``DirectSolver(robot).solve(lengths, start=None)`` for every kind
(``solver``), with two strategies: the paper's 2n equations in alpha_i, beta_i for the planar point
mass (``paper``, ``paper_nlp``) and Newton/IPOPT on the pose for the others (``pose``); results
(``result``, ``pose_result``) and many solves at once (``batch``)."""
from cdpm_nlp.direct.solver import DirectSolver

__all__ = ["DirectSolver"]
