"""Independent re-evaluation of a reported solution in plain NumPy (no CasADi, no solver state),
for every robot kind.

Each cable's end point is recomputed from the reported horizontal tension (vector) h, V and L0 with
the closed form of Eq. (3) in the general form derived in ``statics.cable``, and held against its
attachment point (the point mass itself, or the platform's attachment at the pose); the forces on
the end-effector are summed (Eq. 4) and, for a rigid platform, their moments about the centre of
mass. A solution is only called solved or reached when these numbers are within tolerance.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdpm_nlp.model.robot import Robot
from cdpm_nlp.model.rotations import rotation


def _asinhc(z: np.ndarray) -> np.ndarray:
    """asinh(z)/z, with its series near 0."""
    small = np.abs(z) < 1e-2
    if not small.any():
        return np.arcsinh(z) / z
    out = np.ones_like(z)
    big = ~small
    out[big] = np.arcsinh(z[big]) / z[big]
    z2 = z[small] ** 2
    out[small] = 1.0 - z2 / 6.0 + 3.0 * z2**2 / 40.0 - 5.0 * z2**3 / 112.0
    return out


def end_offsets(H, V, L0, w, EA) -> np.ndarray:
    """(m, 2) offsets [m] of cable ends from their anchors (Eq. 3, general form), elementwise over
    arrays of H, V [N], L0 [m], w [N/m], EA [N] (no warnings: callers check finiteness)."""
    H, V, L0, w, EA = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (H, V, L0, w, EA)))
    with np.errstate(all="ignore"):
        return _offsets(*(v.ravel() for v in (H, V, L0, w, EA)))


def _offsets(H, V, L0, w, EA) -> np.ndarray:
    k, y = _factor_and_drop(H, V, L0, w, EA)
    out = np.empty((H.size, 2))
    out[:, 0] = H * L0 / EA + H * k
    out[:, 1] = y
    return out


def spatial_end_offsets(hx, hy, V, L0, w, EA) -> np.ndarray:
    """(m, 3) offsets [m] of cable ends from their anchors in space (gravity -z), elementwise over
    arrays: the horizontal offset is the horizontal tension vector (hx, hy) [N] times the planar
    closed form's factor of its norm (see ``statics.cable.end_point_spatial``)."""
    hx, hy, V, L0, w, EA = (np.ravel(v) for v in np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (hx, hy, V, L0, w, EA))))
    with np.errstate(all="ignore"):
        k, z = _factor_and_drop(np.hypot(hx, hy), V, L0, w, EA)
        out = np.empty((hx.size, 3))
        out[:, 0] = hx * L0 / EA + hx * k
        out[:, 1] = hy * L0 / EA + hy * k
        out[:, 2] = z
    return out


def _factor_and_drop(H, V, L0, w, EA):
    """The catenary factor k (horizontal offset = H L0/EA + H k; k depends on H only through
    H^2) and the vertical offset, elementwise."""
    a, b = -V, w * L0 - V
    Na, Nb = np.hypot(H, a), np.hypot(H, b)
    ab = a * b
    H2 = H * H
    Q = H2 + np.where(ab < 0, H2 * (H2 + a * a + b * b) / np.maximum(Na * Nb - ab, 1e-300), ab + Na * Nb)
    Q = np.where(Q > 0, np.maximum(Q, 1e-300), 1.0)  # Q = 0 only with H = 0, where the terms over Q vanish
    s = Na + Nb
    z = w * L0 * s / Q
    big = z > 1e6
    if big.any():  # asinh(z)/z * L0 s/Q = (log 2 + log z)/w without forming an overflowing z
        k = np.where(big, (np.log(2.0) + np.log(np.where(big, w * L0 * s, 1.0)) - np.log(np.where(big, Q, 1.0))
                           + 0.25 / np.where(big, z, 1.0) ** 2) / np.where(big, w, 1.0),
                     L0 * s / Q * _asinhc(np.where(big, 0.0, z)))
    else:
        k = L0 * s / Q * _asinhc(z)
    return k, L0 * (w * L0 / 2 - V) / EA + L0 * (a + b) / s


def force_scale(robot: Robot, L0) -> float:
    """Total weight carried, M g + sum w_i L0_i [N]: the scale of the equilibrium error."""
    return float(robot.weight + np.sum(robot.weight_per_length * np.asarray(L0, dtype=float)))


def net_force(robot: Robot, H, V, L0) -> np.ndarray:
    """Resultant [N] of cable forces and weight on the end-effector (zero at equilibrium, Eq. 4)."""
    H, V, L0 = (np.asarray(v, dtype=float) for v in (H, V, L0))
    fx = -np.sum(H)
    fy = np.sum(V - robot.weight_per_length * L0) - robot.weight
    return np.array([fx, fy])


POSITION_TOL = 1e-9  # m, floor of the position tolerance
FORCE_TOL = 1e-9  # of the total weight carried (forces) and of that times the platform size (moments)


@dataclass(frozen=True)
class Verification:
    """An independent check of a solution. max_position_error [m]: largest distance of a cable end
    from its attachment point (or the reported position, or target). equilibrium_error [-]: |net
    force| over the total weight carried. moment_error [-]: |net moment about the centre of mass|
    over the total weight times the platform size (0 for a point mass)."""

    max_position_error: float
    equilibrium_error: float
    moment_error: float = 0.0

    def ok(self, position_tol: float, force_tol: float = FORCE_TOL) -> bool:
        v = (self.max_position_error, self.equilibrium_error, self.moment_error)
        return bool(np.all(np.isfinite(v)) and v[0] <= position_tol and v[1] <= force_tol and v[2] <= force_tol)

    def to_dict(self) -> dict:
        return {"max_position_error": self.max_position_error, "equilibrium_error": self.equilibrium_error,
                "moment_error": self.moment_error}


def position_tol(robot: Robot) -> float:
    return max(POSITION_TOL, 1e-12 * robot.span)


def forces_on_platform(robot: Robot, h, V, L0) -> np.ndarray:
    """(n, dim) pull of each cable on the platform [N]: (-h, V - w L0)."""
    h = np.asarray(h, dtype=float).reshape(robot.n, robot.dim - 1)
    f = np.empty((robot.n, robot.dim))
    f[:, :-1] = -h
    f[:, -1] = np.asarray(V, dtype=float).ravel() - robot.weight_per_length * np.asarray(L0, dtype=float).ravel()
    return f


def wrench(robot: Robot, angles, f: np.ndarray) -> np.ndarray:
    """(dof x n) wrenches of per-cable forces f (n x dim) applied at the attachment points: the
    forces, and for a rigid platform their moments about the centre of mass (planar: a scalar)."""
    if not robot.rigid:
        return f.T
    R = rotation(angles, robot.dim)
    r = (robot.attachments - robot.com) @ R.T
    if robot.dim == 2:
        return np.vstack([f.T, r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]])
    # r x f, written out (np.cross costs more than the rest of the check on these small arrays)
    return np.vstack([f.T, r[:, 1] * f[:, 2] - r[:, 2] * f[:, 1], r[:, 2] * f[:, 0] - r[:, 0] * f[:, 2],
                      r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]])


def cable_ends(robot: Robot, h, V, L0) -> np.ndarray:
    """(n, dim) positions [m] of the cables' free ends, anchor + catenary offset; ``h``: the
    horizontal tensions (n,) in the plane (signed, > 0 toward +x from the anchor), (n, 2) in space."""
    h = np.asarray(h, dtype=float).reshape(robot.n, robot.dim - 1)
    w, EA = robot.weight_per_length, robot.EA
    if robot.dim == 2:  # (end_offsets without its broadcasting: a hot path)
        with np.errstate(all="ignore"):
            off = _offsets(h[:, 0], np.asarray(V, dtype=float).ravel(), np.asarray(L0, dtype=float).ravel(), w, EA)
    else:
        off = spatial_end_offsets(h[:, 0], h[:, 1], V, L0, w, EA)
    return robot.anchors + off


def check(robot: Robot, position, angles, h, V, L0) -> Verification:
    """Verify a pose with its cable unknowns: ends on the attachments, forces and moments balanced."""
    with np.errstate(all="ignore"):
        ends = cable_ends(robot, h, V, L0)
        P = robot.attachment_world(position, angles)
        err = float(np.max(np.linalg.norm(ends - P, axis=1)))
        f = forces_on_platform(robot, h, V, L0)
        scale = force_scale(robot, L0)
        net = f.sum(axis=0)
        net[-1] -= robot.weight
        eq = float(np.linalg.norm(net) / scale)
        mom = 0.0
        if robot.rigid:
            m = wrench(robot, angles, f)[robot.dim:].sum(axis=1)
            mom = float(np.linalg.norm(m) / (scale * max(robot.size, 1e-300)))
    vals = [v if np.isfinite(v) else float("inf") for v in (err, eq, mom)]
    return Verification(*vals)


def verify(robot: Robot, H, V, L0, position=None) -> tuple[Verification, np.ndarray]:
    """Check a planar point mass's solution (H, V, L0): its cable ends at one point, forces
    balanced; ``position`` (a target) defaults to the mean of the cable ends. Returns the
    verification and the position it refers to."""
    with np.errstate(all="ignore"):
        ends = cable_ends(robot, H, V, L0)
        p = ends.mean(axis=0) if position is None else np.asarray(position, dtype=float)
        err = float(np.max(np.hypot(*(ends - p).T)))
        eq = float(np.hypot(*net_force(robot, H, V, L0)) / force_scale(robot, L0))
    return Verification(*(v if np.isfinite(v) else float("inf") for v in (err, eq))), p
