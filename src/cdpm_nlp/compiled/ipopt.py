"""IPOPT's options for the tool's NLPs (``casadi.nlpsol``): cold and warm-started solves."""
from __future__ import annotations


def ipopt_options(max_iter: int = 300) -> dict:
    """IPOPT quiet, to tight tolerances (1e-12), monotone barrier, no exception on failure (the
    caller reads the return status), at most ``max_iter`` iterations."""
    return {
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
        "ipopt.tol": 1e-12,
        "ipopt.constr_viol_tol": 1e-12,
        "ipopt.max_iter": max_iter,
        "ipopt.mu_strategy": "monotone",
        "error_on_fail": False,
    }


def ipopt_warm_options() -> dict:
    """IPOPT from a neighbour's primal-dual solution: small barrier, little push off the bounds.
    Capped at 60 iterations: where it succeeds it takes 20-35, no fewer than a cold solve, and from
    a poor neighbour it could wander for hundreds (the cold solve follows then)."""
    o = ipopt_options(max_iter=60)
    o.update({"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-6,
              "ipopt.warm_start_bound_push": 1e-9, "ipopt.warm_start_bound_frac": 1e-9,
              "ipopt.warm_start_slack_bound_push": 1e-9, "ipopt.warm_start_slack_bound_frac": 1e-9,
              "ipopt.warm_start_mult_bound_push": 1e-9})
    return o
