"""``calibrate``: identify a robot's parameters from measured poses (the public entry point)."""
from __future__ import annotations

import math
import time

import numpy as np

from cdpm_nlp.calibrate.fit import Objective, robust_fit
from cdpm_nlp.calibrate.measurements import Measurements, read_measurements
from cdpm_nlp.calibrate.parameters import DEFAULT, ParameterSet
from cdpm_nlp.calibrate.problem import PoseModel
from cdpm_nlp.calibrate.result import CalibrationResult, PoseResiduals
from cdpm_nlp.calibrate.statistics import statistics
from cdpm_nlp.errors import UsageError

FORCE_GROUPS = {"mass", "mass_per_length", "mass_per_length_each", "EA", "EA_each"}


def _check(meas: Measurements, robot) -> None:
    n, dim = robot.n, robot.dim
    if meas.lengths.ndim != 2 or meas.lengths.shape[1] != n:
        raise UsageError(f"measurements: lengths must be (poses, {n}) (one commanded length per cable)")
    if meas.position.shape != (meas.count, dim):
        raise UsageError(f"measurements: position must be (poses, {dim})")
    if meas.angles is not None and meas.angles.shape != (meas.count, robot.n_angles):
        raise UsageError(f"measurements: angles must be (poses, {robot.n_angles}) [rad]")
    if meas.tensions is not None and meas.tensions.shape != (meas.count, 2 * n):
        raise UsageError(f"measurements: tensions must be (poses, {2 * n}): anchor ends, then platform ends [N]")


def _targets(meas: Measurements, robot) -> tuple[np.ndarray, np.ndarray]:
    """(y (K, m), sigma scale (m) selector): measured values with NaN where not measured."""
    K, n, na = meas.count, robot.n, robot.n_angles
    ang = meas.angles if meas.angles is not None else np.full((K, na), np.nan)
    ten = meas.tensions if meas.tensions is not None else np.full((K, 2 * n), np.nan)
    return np.hstack([meas.position, ang, ten]), np.array([0] * robot.dim + [1] * na + [2] * (2 * n))


def _pose_errors(d: np.ndarray, robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per pose: position error norm [m], largest angle error [deg], RMS tension error [N]."""
    dim, na = robot.dim, robot.n_angles
    pos = np.linalg.norm(d[:, :dim], axis=1)
    with np.errstate(all="ignore"):
        ang = np.degrees(np.nanmax(np.abs(d[:, dim:dim + na]), axis=1)) if na else np.full(len(d), np.nan)
        t = d[:, dim + na:]
        cnt = np.isfinite(t).sum(axis=1)
        ten = np.where(cnt > 0, np.sqrt(np.nansum(t**2, axis=1) / np.maximum(cnt, 1)), np.nan)
    return pos, ang, ten


def _verify(robot, model: PoseModel, X: np.ndarray) -> float:
    """The largest position error of the independent check of every pose's equilibrium [m]
    (``statics.verify.check``; inf where a force balance fails)."""
    from cdpm_nlp.model.offsets import unstretched
    from cdpm_nlp.statics.verify import check, position_tol

    body = robot
    Lr, Fr = model.scales[:2]
    dim, dof = body.dim, body.dof
    worst = 0.0
    for k, x in enumerate(X):
        u = x[dof:].reshape(body.n, dim) * Fr
        ver = check(body, x[:dim] * Lr, x[dim:dof], u[:, :-1], u[:, -1], unstretched(robot, model.L[k], "lengths"))
        worst = max(worst, ver.max_position_error if ver.ok(position_tol(body)) else math.inf)
    return worst


def _advice(res_names, stats, groups, meas: Measurements, rejected, scale) -> list[str]:
    out = []
    has_t = meas.tensions is not None and np.isfinite(meas.tensions).any()
    for combo in stats.unidentified:
        names = ", ".join(res_names[j] for j in combo)
        if not has_t and {groups[j] for j in combo} & FORCE_GROUPS:
            out.append(f"the data cannot separate {names}: positions alone fix only the ratios of the platform "
                       "mass, the cables' weight and EA (scaling every force leaves every shape unchanged); measure "
                       "tensions (tension_anchor_i_N) or keep one of them fixed (leave it out of --estimate)")
        else:
            out.append(f"the data cannot separate {names}: add poses that move them differently "
                       "(--suggest-poses K) or leave one of them out of --estimate; they were kept at their nominal values")
    for combo in stats.weak:
        names = ", ".join(res_names[j] for j in combo)
        out.append(f"poorly separated (condition number {stats.condition:.3g}): {names}; --suggest-poses K "
                   "proposes the poses that separate them best (D-optimal)")
    if rejected:
        out.append(f"rows {', '.join(map(str, rejected))} were given weight 0 (outliers: residual beyond the 99.99 % "
                   "chi-square bound of the robust noise scale); check those measurements")
    if math.isfinite(scale) and scale > 3:
        out.append(f"the residuals are {scale:.3g} times the stated standard deviations: the noise is larger "
                   "than stated, or the model misses a parameter that was not estimated")
    return out


def calibrate(scenario, measurements, estimate=None, *, sigma_position: float = 1e-4,
              sigma_angle_deg: float = 0.01, sigma_tension: float = 1.0, robust: bool = True,
              suggest: int = 0, candidates=None) -> CalibrationResult:
    """Identify the parameters ``estimate`` (groups of ``calibrate.parameters.GROUPS``; None: anchors,
    mass_per_length, EA, length_offset) of ``scenario``'s robot (a scenario or a robot, any kind)
    from ``measurements`` (a ``Measurements`` or the path of a measurements CSV). ``sigma_*``: the
    standard deviations of the measured position [m], angles [deg] and tensions [N] (their ratios
    weigh the residuals; the standard errors are scaled by the fit's noise scale). ``robust``:
    poses that fit far worse than the others get weight 0. ``suggest``: how many further poses to
    propose (D-optimal over ``candidates``, a list of (position [m], orientation [deg] or None),
    default the scenario's workspace grid, else a grid over the measured poses)."""
    t0 = time.perf_counter()
    robot = getattr(scenario, "robot", scenario)
    meas = measurements if isinstance(measurements, Measurements) else read_measurements(measurements, robot)
    _check(meas, robot)
    for name, v in (("sigma_position", sigma_position), ("sigma_angle_deg", sigma_angle_deg),
                    ("sigma_tension", sigma_tension)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise UsageError(f"{name}: must be a finite number > 0, got {v!r}")
    params = ParameterSet(robot, DEFAULT if estimate is None else tuple(estimate))
    model = PoseModel(robot, meas.lengths)
    X0 = model.initial(robot, meas.position, meas.angles)
    y, kind = _targets(meas, robot)
    sigma = np.array([sigma_position, math.radians(sigma_angle_deg), sigma_tension])[kind]
    obj = Objective(model, params, y, sigma, slice(robot.dim, robot.dim + robot.n_angles), X0)
    before = obj.evaluate(params.theta0)[0]
    theta, res, w, its = robust_fit(obj, params.theta0, robust)
    r, J = res.stacked(w)
    stats = _reported(statistics(r, J), params, theta)
    calibrated = params.robot_at(theta)
    verr = _verify(calibrated, model, obj.X)
    pb, ab, tb = _pose_errors(before.r * sigma, robot)
    pa, aa, ta = _pose_errors(res.r * sigma, robot)
    residuals = PoseResiduals(meas.rows, pb, pa, ab, aa, tb, ta)
    rejected = [r_ for r_, wk in zip(meas.rows, w) if wk == 0]
    groups = tuple(p.group for p in params.params)
    advice = _advice(params.names, stats, groups, meas, rejected, stats.scale)
    sig = {"position_m": sigma_position, "angle_deg": sigma_angle_deg, "tension_N": sigma_tension}
    out = CalibrationResult(tuple(params.names), tuple(p.unit for p in params.params), groups,
                            params.reported(params.theta0)[0], params.reported(theta)[0], stats, residuals, w, calibrated, robot, its, 0.0, verr, sig, tuple(advice),
                            (), meas.source)
    if suggest:
        from cdpm_nlp.calibrate.design import suggest_poses

        sugg, se_after = suggest_poses(scenario, out, params, model, obj, J, suggest, candidates)
        out = _replace(out, suggestions=tuple(sugg), extra={"se_after_suggestions": se_after})
    return _replace(out, time_s=time.perf_counter() - t0)


def _reported(stats, params, theta):
    """The statistics of theta as reported (a log parameter's value: ``ParameterSet.reported``)."""
    from dataclasses import replace

    vals, cov = params.reported(theta, stats.covariance)
    return replace(stats, covariance=cov, se=stats.se * np.where(params.log, vals, 1.0))


def _replace(res: CalibrationResult, **kw) -> CalibrationResult:
    from dataclasses import replace

    return replace(res, **kw)
