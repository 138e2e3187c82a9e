"""What ignoring sag costs: where the lengths of a straight-cable model really put the end-effector,
for every robot kind (``solver.SagCostSolver``; its result ``cost.SagCost``; the closed form of
the straight model's least-norm tensions in ``closed``)."""
