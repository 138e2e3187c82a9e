"""Direct kinematics: ``DirectSolver(robot).solve(lengths, start=None)`` for every kind
(``solver``), with two strategies: for the planar point mass, Newton's method on the complementary
energy in the cables' end forces (H_i, V_i), whose optimum solves the paper's 2n equations
(``paper``, ``paper_nlp``); for the others, Newton's method and IPOPT on the pose (``pose``).
One result type for every kind (``result``) and many solves at once (``batch``)."""
from cdpm_nlp.direct.solver import DirectSolver

__all__ = ["DirectSolver"]
