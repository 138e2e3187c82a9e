"""Irvine's elastic catenary for one cable (paper Eqs. 1-3), as CasADi expressions.

Conventions (per cable, anchor at the origin, arclength S from the anchor):
``H`` [N] is the horizontal tension component, > 0 when the cable runs toward +x from its anchor;
``V`` [N] is the vertical reaction at the anchor, > 0 up; ``w = m g`` [N/m] the weight per unit
unstretched length; ``EA`` [N] the axial stiffness; ``L0`` [m] the unstretched length.
The tension is ``N(S) = sqrt(H^2 + (w S - V)^2)`` and Eq. (2) integrates to

    x(S) = H S / EA + (H / w) [asinh((w S - V)/|H|) + asinh(V/|H|)]
    y(S) = (w S^2/2 - V S) / EA + (N(S) - N(0)) / w

The paper's printed Eq. (3) has ``alpha`` instead of ``|alpha|`` inside the asinh, which is right
only for H > 0 (for H < 0 it mirrors the catenary part to the wrong side); it is also singular at
H = 0 (a vertical cable) and at w = 0. With a = -V, b = w L0 - V, Na = N(0), Nb = N(L0) and
``Q = H^2 + a b + Na Nb`` the same functions are, exactly,

    x = H L0/EA + H L0 (Na + Nb)/Q * asinhc(z),   z = w L0 (Na + Nb)/Q,  asinhc(z) = asinh(z)/z
    y = L0 (w L0/2 - V)/EA + L0 (a + b)/(Na + Nb)

(from asinh p - asinh q = asinh(p sqrt(1+q^2) - q sqrt(1+p^2))). Q >= 2 H^2 and Q > 0 unless H = 0
with a tension zero inside the span (a folded cable, a true singularity), so these forms are finite
and smooth for H of either sign, for H = 0 (vertical cable), for w -> 0 (straight elastic bar) and
for a lowest point inside the span. This module knows nothing of solvers or files.
"""
from __future__ import annotations

from functools import lru_cache

import casadi as ca

_Z_SERIES = 1e-2  # below this |z| the Taylor series of asinh(z)/z is exact to machine precision


def asinhc(z):
    """asinh(z)/z, smooth through z = 0 (series for small z: error < z^8/20)."""
    small = z * z < _Z_SERIES**2
    z_safe = ca.if_else(small, 1.0, z)
    z2 = z * z
    series = 1.0 - z2 / 6.0 + 3.0 * z2**2 / 40.0 - 5.0 * z2**3 / 112.0
    return ca.if_else(small, series, ca.asinh(z_safe) / z_safe)


def _parts(H, V, L0, w):
    return _parts_h2(H**2, V, L0, w)


def _parts_h2(H2, V, L0, w):
    """(a, b, Na, Nb, Q) from the squared horizontal tension H2 [N^2]: the planar H enters only
    through H^2 (and the spatial horizontal tension vector through its squared norm)."""
    a = -V
    b = w * L0 - V
    Na = ca.sqrt(H2 + a**2)
    Nb = ca.sqrt(H2 + b**2)
    # Q = H^2 + a b + Na Nb; when a b < 0 (lowest point inside the span) the last two terms cancel,
    # so use a b + Na Nb = H^2 (H^2 + a^2 + b^2) / (Na Nb - a b) there.
    ab = a * b
    Q = H2 + ca.if_else(ab < 0, H2 * (H2 + a**2 + b**2) / ca.fmax(Na * Nb - ab, 1e-300), ab + Na * Nb)
    # Q = 0 only for H = 0 with a zero of tension inside the span (a folded vertical cable); there
    # every term that divides by Q carries a factor H (or H^2) and is 0.
    Q = ca.if_else(Q > 0, ca.fmax(Q, 1e-300), 1.0)
    return a, b, Na, Nb, Q


_Z_LOG = 1e6  # above this z, asinh(z) = log(2 z) + 1/(4 z^2) to machine precision


def _catenary_factor(L0, w, Na, Nb, Q):
    """L0 (Na + Nb)/Q * asinhc(z), z = w L0 (Na + Nb)/Q, without overflow.

    For large z (an almost unloaded, almost vertical cable with its lowest point inside the span)
    z itself can overflow; there L0 (Na + Nb)/Q * asinh(z)/z = (log 2 + log z + 1/(4 z^2)) / w.
    Each branch is evaluated on safe arguments, so that neither it nor its derivatives overflow
    where the other branch is selected (CasADi differentiates both).
    """
    s = Na + Nb
    num = w * L0 * s
    big = num > _Z_LOG * Q
    Qn = ca.if_else(big, 1.0, Q)
    normal = L0 * s / Qn * asinhc(ca.if_else(big, 0.0, num / Qn))
    Qb, numb, wb = ca.if_else(big, Q, 1.0), ca.if_else(big, num, 1.0), ca.if_else(big, w, 1.0)
    large = (ca.log(2.0) + ca.log(numb) - ca.log(Qb) + Qb**2 / (4.0 * numb**2)) / wb
    return ca.if_else(big, large, normal)


def end_point(H, V, L0, w, EA):
    """Offset (x, y) [m] of the point at unstretched arclength L0 from the anchor (Eq. 3, general form)."""
    a, b, Na, Nb, Q = _parts(H, V, L0, w)
    x = H * L0 / EA + H * _catenary_factor(L0, w, Na, Nb, Q)
    y = L0 * (w * L0 / 2 - V) / EA + L0 * (a + b) / (Na + Nb)
    return x, y


def end_point_spatial(hx, hy, V, L0, w, EA):
    """Offset (x, y, z) [m] of the free end of a cable in space (gravity -z), from its anchor.

    The cable lies in the vertical plane of its horizontal tension h = (hx, hy) [N] (the force on
    the anchor's side points along -h). The planar closed form's horizontal offset is H times a
    factor that depends on H only through H^2, so in space it is the vector h times the same
    factor of |h|^2: no angle, no division by the horizontal distance, smooth through h = 0 (a
    vertical cable), where the Jacobian in h is the horizontal compliance times the identity.
    For h = (H, 0) it is the planar (x, 0, y) exactly.
    """
    a, b, Na, Nb, Q = _parts_h2(hx**2 + hy**2, V, L0, w)
    k = _catenary_factor(L0, w, Na, Nb, Q)
    z = L0 * (w * L0 / 2 - V) / EA + L0 * (a + b) / (Na + Nb)
    return hx * L0 / EA + hx * k, hy * L0 / EA + hy * k, z


def tensions(H, V, L0, w):
    """Tension [N] at the anchor and at the end-effector end."""
    _, _, Na, Nb, _ = _parts(H, V, L0, w)
    return Na, Nb


def tension_integral(H, V, L0, w):
    """Integral of N(S) over [0, L0] [N m], in a form finite at w = 0."""
    a, b, Na, Nb, Q = _parts(H, V, L0, w)
    s = Na + Nb
    return 0.5 * L0 * (0.5 * s + (a + b) ** 2 / (2 * s)) + 0.5 * H**2 * _catenary_factor(L0, w, Na, Nb, Q)


def stretched_length(H, V, L0, w, EA):
    """Stretched length [m]: L0 + (1/EA) * integral of N dS (linear elasticity, N = EA(nu - 1))."""
    return L0 + tension_integral(H, V, L0, w) / EA


def complementary_energy(H, V, L0, w, EA):
    """Complementary energy [J] whose gradient in (H, V) is (x, -y) of ``end_point``.

    Pi*(H, V) = integral of (N + N^2/(2 EA)) dS. N is a norm of an affine function of (H, V), so Pi*
    is convex, strictly so for finite EA: the basis of the unique, stable direct solution.
    """
    a, b, _, _, _ = _parts(H, V, L0, w)
    elastic = L0 / (2 * EA) * (H**2 + (a * a + a * b + b * b) / 3.0)
    return tension_integral(H, V, L0, w) + elastic


@lru_cache(maxsize=None)
def functions() -> dict[str, ca.Function]:
    """Named CasADi functions of one cable, built once: inputs (H, V, L0, w, EA)."""
    H, V, L0, w, EA = (ca.SX.sym(s) for s in ("H", "V", "L0", "w", "EA"))
    x, y = end_point(H, V, L0, w, EA)
    ta, te = tensions(H, V, L0, w)
    ins, names = [H, V, L0, w, EA], ["H", "V", "L0", "w", "EA"]
    hv = ca.vertcat(H, V)
    return {
        "end_point": ca.Function("cable_end_point", ins, [x, y], names, ["x", "y"]),
        "tensions": ca.Function("cable_tensions", ins, [ta, te], names, ["anchor", "end"]),
        "stretched_length": ca.Function(
            "cable_stretched_length", ins, [stretched_length(H, V, L0, w, EA)], names, ["length"]
        ),
        "flexibility": ca.Function(
            "cable_flexibility", ins, [ca.jacobian(ca.vertcat(x, y), hv)], names, ["J"]
        ),
    }
