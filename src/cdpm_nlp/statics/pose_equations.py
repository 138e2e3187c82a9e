"""The statics of a cable robot with a point-mass or rigid platform, planar or spatial, as CasADi
expressions: one mechanism for the direct and the inverse problem.

Per cable i the unknowns are its horizontal tension (H_i signed in the plane; the vector h_i in
space), its vertical anchor reaction V_i [N] and its unstretched length L0_i [m]. The cable lies in
the vertical plane of h_i, and its free end is offset from the anchor by the closed form of
``statics.cable`` (in space: h_i times a factor of |h_i|^2, smooth for a vertical cable). Its pull on the
platform is f_i = (-h_i, V_i - w_i L0_i) (Eq. 4 per cable). The equations:

    a_i + offset_i(h_i, V_i, L0_i) = p + R b_i                      (compatibility, Eq. 5, dim per cable)
    sum f_i - M g e_up = 0                                          (forces, Eq. 4)
    sum (R (b_i - c)) x f_i = 0                                     (moments about the centre of mass)

In the plane the cross product is the scalar r_x f_y - r_y f_x. The expressions are homogeneous:
lengths over a length scale and forces over a force scale give the same equations.
"""
from __future__ import annotations

import casadi as ca

from cdpm_nlp.statics import cable


def rotation_sx(angles, dim: int):
    """Rotation matrix (CasADi) from radians: planar R(theta); spatial Rz(yaw) Ry(pitch) Rx(roll)."""
    if dim == 2:
        c, s = ca.cos(angles[0]), ca.sin(angles[0])
        return ca.vertcat(ca.horzcat(c, -s), ca.horzcat(s, c))
    r, p, y = angles[0], angles[1], angles[2]
    rz = ca.vertcat(ca.horzcat(ca.cos(y), -ca.sin(y), 0), ca.horzcat(ca.sin(y), ca.cos(y), 0), ca.horzcat(0, 0, 1))
    ry = ca.vertcat(ca.horzcat(ca.cos(p), 0, ca.sin(p)), ca.horzcat(0, 1, 0), ca.horzcat(-ca.sin(p), 0, ca.cos(p)))
    rx = ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, ca.cos(r), -ca.sin(r)), ca.horzcat(0, ca.sin(r), ca.cos(r)))
    return ca.mtimes(rz, ca.mtimes(ry, rx))


def offset(h, V, L0, w, EA, dim: int):
    """Free end minus anchor [m] (a dim-vector); h is a scalar (planar) or a 2-vector (spatial)."""
    if dim == 2:
        x, y = cable.end_point(h, V, L0, w, EA)
        return ca.vertcat(x, y)
    x, y, z = cable.end_point_spatial(h[0], h[1], V, L0, w, EA)
    return ca.vertcat(x, y, z)


def h_squared(h):
    return ca.sumsqr(h)


def end_tensions(h, V, L0, w):
    """(anchor, platform end) tensions [N]: sqrt(|h|^2 + V^2), sqrt(|h|^2 + (w L0 - V)^2)."""
    h2 = h_squared(h)
    return ca.sqrt(h2 + V**2), ca.sqrt(h2 + (w * L0 - V) ** 2)


def cross(r, f, dim: int):
    if dim == 2:
        return r[0] * f[1] - r[1] * f[0]
    return ca.cross(r, f)


class Statics:
    """The symbolic equations for one robot shape (dimension, cable count, point or rigid).

    Symbols: ``q`` pose (position, then angles for a rigid platform), ``u`` per-cable
    (h, V) stacked cable by cable (dim values each), ``L0``; parameters ``anc`` (n x dim),
    ``att`` (n x dim, body frame), ``com`` (dim), ``w``, ``EA`` (n), ``W`` (weight).
    """

    def __init__(self, dim: int, n: int, rigid: bool) -> None:
        self.dim, self.n, self.rigid = dim, n, rigid
        self.na = (1 if dim == 2 else 3) if rigid else 0
        self.q = ca.SX.sym("q", dim + self.na)
        self.u = ca.SX.sym("u", n * dim)
        self.L0 = ca.SX.sym("L0", n)
        self.anc, self.att = ca.SX.sym("anchor", n, dim), ca.SX.sym("attachment", n, dim)
        self.com, self.w, self.EA, self.W = ca.SX.sym("com", dim), ca.SX.sym("w", n), ca.SX.sym("EA", n), ca.SX.sym("W")
        self.params = ca.vertcat(ca.vec(self.anc), ca.vec(self.att), self.com, self.w, self.EA, self.W)

    def h(self, i: int):
        d = self.dim
        return self.u[i * d] if d == 2 else self.u[i * d:i * d + 2]

    def V(self, i: int):
        return self.u[i * self.dim + self.dim - 1]

    def rotation(self, q=None):
        q = self.q if q is None else q
        return rotation_sx(q[self.dim:], self.dim) if self.rigid else ca.SX.eye(self.dim)

    def attachment_world(self, q=None):
        """(n x dim) attachment points in the world frame at pose q."""
        q = self.q if q is None else q
        R = self.rotation(q)
        return ca.repmat(q[:self.dim].T, self.n, 1) + ca.mtimes(self.att, R.T)

    def force(self, i: int):
        """Pull of cable i on the platform (world frame)."""
        return ca.vertcat(-self.h(i), self.V(i) - self.w[i] * self.L0[i])

    def compatibility(self, q=None):
        q = self.q if q is None else q
        P = self.attachment_world(q)
        rows = [self.anc[i, :].T + offset(self.h(i), self.V(i), self.L0[i], self.w[i], self.EA[i], self.dim)
                - P[i, :].T for i in range(self.n)]
        return ca.vertcat(*rows)

    def net_force(self):
        up = ca.DM.zeros(self.dim)
        up[self.dim - 1] = 1.0
        return sum((self.force(i) for i in range(self.n)), ca.SX.zeros(self.dim)) - self.W * up

    def net_moment(self, q=None):
        """Moment of the cable pulls about the centre of mass (the weight has none there)."""
        q = self.q if q is None else q
        R = self.rotation(q)
        terms = [cross(ca.mtimes(R, (self.att[i, :] - self.com.T).T), self.force(i), self.dim) for i in range(self.n)]
        return sum(terms[1:], terms[0])

    def balance(self, q=None):
        """Forces, then (rigid platform) moments about the centre of mass."""
        return ca.vertcat(self.net_force(), self.net_moment(q)) if self.rigid else self.net_force()

    def generalized_force(self):
        """-dU/dq: the cable pulls and the weight projected on the pose coordinates (zero exactly
        at equilibrium; its Jacobian, with u following q through compatibility, is minus the
        Hessian of the potential energy, symmetric)."""
        P = self.attachment_world()
        Q = ca.SX.zeros(self.q.shape[0])
        for i in range(self.n):
            Q += ca.mtimes(ca.jacobian(P[i, :].T, self.q).T, self.force(i))
        R = self.rotation()
        zc = (self.q[:self.dim] + ca.mtimes(R, self.com))[self.dim - 1]
        return Q - self.W * ca.gradient(zc, self.q)

    def tensions(self):
        """(n) anchor and (n) platform-end tensions."""
        ta, te = zip(*(end_tensions(self.h(i), self.V(i), self.L0[i], self.w[i]) for i in range(self.n)))
        return ca.vertcat(*ta), ca.vertcat(*te)

    def chords(self, q=None):
        """(n) straight distances anchor to attachment [m]."""
        P = self.attachment_world(self.q if q is None else q)
        return ca.vertcat(*[ca.norm_2(P[i, :] - self.anc[i, :]) for i in range(self.n)])
