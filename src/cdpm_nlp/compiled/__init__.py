"""CasADi plumbing shared by every solver: C compilation of ``ca.Function``s (``jit``),
calls from NumPy without per-call conversions (``fastcall``), the active-set Newton method with its
certification (``newton``), and the solver-failure policy (``status``: IPOPT's status as a small enum)."""
