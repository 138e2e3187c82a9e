"""The straight-cable model's answer in closed form, for every robot kind: where the least-norm
tensions T = A^+ b (A the unit chord directions, and for a rigid platform their moments; b the
weight) lie strictly within every cable's bounds, they are the optimum of its 'tension' IK (a
convex QP whose bounds are then inactive), and the lengths are L0_i = l_i / (1 + T_i/EA_i)."""
from __future__ import annotations

import numpy as np

from cdpm_nlp.model.robot import Robot
from cdpm_nlp.model.rotations import rotation
from cdpm_nlp.statics.verify import wrench


def least_norm_tensions(A: np.ndarray, b: np.ndarray, tmin: np.ndarray, tmax: np.ndarray) -> np.ndarray | None:
    """The minimum-2-norm tensions T [N] with A T = b, or None unless every T_i lies strictly inside
    [tmin_i, tmax_i] (then it is the optimum of min |T|^2 under the bounds too) and the balance
    holds to 1e-10 of |b|."""
    if A.shape[0] > A.shape[1]:
        return None
    try:  # a T = A^T y that balances is the least-norm one (it lies in A's row space)
        T = A.T @ np.linalg.solve(A @ A.T, b)
    except np.linalg.LinAlgError:
        return None
    if not (np.all(np.isfinite(T)) and np.all(T > tmin * (1 + 1e-9)) and np.all(T < tmax * (1 - 1e-9))):
        return None
    if np.linalg.norm(A @ T - b) > 1e-10 * np.linalg.norm(b):
        return None
    return T


def least_norm_tensions_many(W: np.ndarray, b: np.ndarray, tmin: np.ndarray, tmax: np.ndarray):
    """``least_norm_tensions`` for K problems at once, W (K, n, m) holding each A^T: (ok (K,),
    T (K, n)), with the same tests (A as wide as it is tall, the bounds strictly inside, the
    balance to 1e-10 of |b|); T is meaningless where ok is False."""
    K, n, m = W.shape
    with np.errstate(all="ignore"):
        AAt = np.einsum("kni,knj->kij", W, W)
        ok = np.full(K, m <= n) & np.isfinite(AAt).all(axis=(1, 2))
        ok &= np.abs(np.linalg.det(np.where(ok[:, None, None], AAt, np.eye(m)))) > 0
        y = np.zeros((K, m))
        if ok.any():
            y[ok] = np.linalg.solve(AAt[ok], np.broadcast_to(b, (int(ok.sum()), m))[..., None])[..., 0]
        T = np.einsum("kni,ki->kn", W, y)
        ok &= np.all(np.isfinite(T), axis=1) & np.all(T > tmin * (1 + 1e-9), axis=1) \
            & np.all(T < tmax * (1 - 1e-9), axis=1)
        ok &= np.linalg.norm(np.einsum("kni,kn->ki", W, T) - b, axis=1) <= 1e-10 * np.linalg.norm(b)
    return ok, T


def weight_wrench(robot: Robot) -> np.ndarray:
    """b: the wrench the cables hold (the weight [N] along the vertical axis, no moment)."""
    b = np.zeros(robot.dof)
    b[robot.dim - 1] = robot.weight
    return b


def closed_form(robot: Robot, bounds, target, angles) -> tuple[np.ndarray, np.ndarray] | None:
    """(L0 [m], T [N]) of the straight model at the pose (target [m], angles [rad]) from
    ``least_norm_tensions`` within ``bounds`` (tmin, tmax), or None."""
    r = robot
    P = r.attachment_world(target, angles) if r.rigid else np.asarray(target, dtype=float) + r.attachments
    d = r.anchors - P  # toward the anchors
    l = np.linalg.norm(d, axis=1)
    if not np.all(l > 0):
        return None
    T = least_norm_tensions(wrench(r, angles, d / l[:, None]), weight_wrench(r), *bounds)
    return None if T is None else (l / (1 + T / r.EA), T)


def closed_forms(robot: Robot, bounds, pts: np.ndarray, angles: np.ndarray):
    """``closed_form`` at every pose (rows of pts [m], of angles [rad]: (K, n_angles), or (1, n_angles)
    for all), stacked, with the straight cables' forces per cable (h, V) [N], the cable's weight added at
    the anchor (``statics.start.cable_guess``): (ok (K,), L0 (K, n), forces (K, n, dim)); L0 and the
    forces are meaningless where ok is False."""
    r = robot
    if r.rigid:
        R = np.array([rotation(row, r.dim) for row in np.asarray(angles, dtype=float)])  # (1 or K, dim, dim)
        att = pts[:, None, :] + r.attachments @ R.transpose(0, 2, 1)
    else:
        att = pts[:, None, :] + r.attachments[None]
    d = r.anchors[None] - att  # toward the anchors
    l = np.linalg.norm(d, axis=2)
    with np.errstate(all="ignore"):
        u = d / l[..., None]
        if r.rigid:  # statics.verify.wrench: the forces, then their moments about the centre of mass
            arm = np.broadcast_to((r.attachments - r.com) @ R.transpose(0, 2, 1), u.shape)
            mom = arm[..., 0:1] * u[..., 1:2] - arm[..., 1:2] * u[..., 0:1] if r.dim == 2 else np.cross(arm, u)
            W = np.concatenate([u, mom], axis=2)  # (K, n, dof): A^T
        else:
            W = u
        ok, T = least_norm_tensions_many(W, weight_wrench(r), *bounds)
        ok &= np.all(l > 0, axis=1)
        L0 = l / (1 + T / r.EA)
        f = u * T[..., None]
        F = np.concatenate([-f[..., :-1], (f[..., -1] + r.weight_per_length * L0)[..., None]], axis=2)
    return ok, L0, F
