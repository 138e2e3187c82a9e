"""Standalone C for a controller, for every robot kind (``cdpm-nlp export``): the certified Newton
step of the inverse problem on a fixed active set, generated from the NLP's CasADi expressions.

The generated files need nothing beyond the C standard library and libm:

- ``cdpm_<slug>.h``: the API, sizes as macros, the state struct, the status codes;
- ``cdpm_<slug>.c``: CasADi's code generation of two functions, the NLP's parameters and bounds as
  functions of the step's input (the target or pose) and the gradient, constraints, Jacobian and
  Hessian of the Lagrangian of the NLP (from ``compiled.newton.kkt_function``), then a hand-written
  step: the secant predictor through the last two solutions, at most K Newton iterations on the
  KKT system of the state's active set (an LU factorisation by cable blocks, the KKT matrix being
  block-arrowhead, with one step of iterative refinement), then the certification of
  ``compiled.newton.solve``: KKT residual, every inactive bound and row held within 1e-10, every
  active multiplier with its bound's sign, the reduced Hessian positive definite;
- ``README.txt``: how to build and call it.

Status of ``cdpm_<slug>_step``: 0 certified (the state is updated), 1 the active set changed (a
bound or row became violated, or an active multiplier changed sign: re-solve with the Python tool),
2 not certified (no convergence within K iterations, singular or non-finite, not a strict local
minimum), 3 outside the exported domain. On any status but 0 the state is left unchanged.

One pipeline (this module: the arguments, the start solve, the files) on a strategy that supplies
what differs: ``export.scan`` for the planar point mass (``inverse.scan_nlp``'s NLP, its exact
domain), ``export.pose`` for every other kind (``inverse.pose_nlp``'s). The files' text is
``export.source`` and ``export.text``, the generic C ``export.core`` and ``export.linalg``.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from cdpm_nlp.errors import UsageError
from cdpm_nlp.export import pose, scan
from cdpm_nlp.export.core import DEFAULT_ITERATIONS, Export, _arr, slug
from cdpm_nlp.export.source import generate
from cdpm_nlp.model.settings import OBJECTIVES

__all__ = ["ALLOWED_INCLUDES", "DEFAULT_ITERATIONS", "Export", "build_export", "check_start", "export_c",
           "files_of", "includes", "state_of", "strategy_of"]

ALLOWED_INCLUDES = ("math.h", "string.h", "stdio.h", "stdlib.h")


def strategy_of(robot):
    """The export strategy of a robot: ``export.scan`` for a planar point mass, else ``export.pose``."""
    return scan if robot.planar_point else pose


def state_of(result) -> dict:
    """The C state of a reached ``InverseResult`` by field of the generated struct (that of its
    robot's strategy)."""
    if result.robot is not None and not result.robot.planar_point:
        return pose.state_of(result)
    return scan.state_of(result)


def files_of(name: str) -> tuple[str, ...]:
    """The file names an export of the scenario ``name`` writes."""
    pre = f"cdpm_{slug(name)}"
    return (f"{pre}.c", f"{pre}.h", "README.txt")


def check_start(scenario, start=None, orientation=None):
    """The export's start input for the scenario's strategy (the default where None); UsageError on
    bad input, before any work."""
    return strategy_of(scenario.robot).start_of(scenario, start, orientation)


def build_export(scenario, objective: str | None = None, iterations: int = DEFAULT_ITERATIONS, start=None,
                 orientation=None, lambda_max: float | None = None) -> Export:
    """The C export of a scenario (nothing written): the start solution by the Python solver
    (``start`` [m], ``orientation`` [deg] for a rigid platform; defaults: ``check_start``), then the
    generated code. UsageError on bad arguments or an unusable start."""
    s, settings = strategy_of(scenario.robot), scenario.inverse
    obj = settings.objective if objective is None else objective
    if obj not in OBJECTIVES:
        raise UsageError(f"--objective: must be one of {', '.join(OBJECTIVES)}, got {obj!r}")
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise UsageError(f"--iterations: must be an integer >= 1, got {iterations!r}")
    lm = settings.lambda_max if lambda_max is None else float(lambda_max)
    if not lm > 0:
        raise UsageError(f"--lambda-max: must be > 0, got {lm!r}")
    st = s.start_of(scenario, start, orientation)
    b, res = s.solve_start(scenario, obj, lm, st)
    where = ", ".join(f"{v:g}" for v in np.concatenate([np.ravel(v) for v in st]))
    if not res.reached:
        why = res.reason or res.status.value
        raise UsageError(f"--start: the {s.INPUT} ({where}) is not reached ({why}); choose another start inside "
                         "the workspace")
    if not res.optimal:
        raise UsageError(f"--start: the solution at ({where}) is not certified optimal; choose another start")
    try:
        state = s.state_of(res)
    except UsageError:
        state = None
    if state is None or state["lam_g"].size != b.ng or state["x_at"].size != b.nx:
        raise UsageError(f"--start: the solution at ({where}) has no certified active set of this problem; "
                         "choose another start")
    active, free = int(np.sum((b.lbg == b.ubg) | (state["g_at"] != 0))), int(np.sum(state["x_at"] == 0))
    if active > free:
        raise UsageError(f"--start: the optimum at the start is degenerate ({active} active constraints for {free} "
                         "free variables), which the Newton step cannot follow; choose another start or objective")
    pre = f"cdpm_{slug(scenario.name)}"
    first = tuple(float(v) for v in np.ravel(state[s.STATE[0][0]]))  # the solution's target or pose
    return Export(generate(s, b, pre, scenario.name, state, iterations, first), pre, b, first, state, iterations)


def export_c(scenario, out, **kw) -> tuple[Export, list[Path]]:
    """Write the export of ``build_export(scenario, **kw)`` into folder ``out`` (each file atomically,
    once all are generated); returns it and the paths written."""
    from cdpm_nlp.io import folder_problem, write_text

    out = Path(out)
    why = folder_problem(out, files_of(scenario.name))
    if why is not None:
        raise UsageError(f"--out: {why}")
    ex = build_export(scenario, **kw)
    files = {name: with_offsets(text, scenario.robot, ex.prefix) if name.endswith(".h") else text
             for name, text in ex.files.items()}
    return ex, [write_text(out / name, text) for name, text in files.items()]


def with_offsets(header: str, robot, prefix: str) -> str:
    """The header with the winches' zeros where a cable has a ``length_offset`` (``model.offsets``):
    the code works in unstretched lengths L0, a winch is commanded L0_i - offset_i."""
    from cdpm_nlp.model.offsets import has_offsets, offsets

    M = prefix.upper()
    line = f"#define {M}_N "
    if not has_offsets(robot) or line not in header:
        return header
    at = header.index("\n", header.index(line)) + 1
    text = (f"/* winch zeros [m] (the scenario's length_offset): the outputs are unstretched lengths L0; "
            f"command winch i with L0[i] - {M}_LENGTH_OFFSET[i] */\n"
            f"#define {M}_LENGTH_OFFSET {_arr(offsets(robot))}\n")
    return header[:at] + text + header[at:]


def includes(source: str) -> list[str]:
    """The headers a C source includes."""
    return re.findall(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]', source, flags=re.M)
