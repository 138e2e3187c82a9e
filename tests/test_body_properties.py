"""Properties of the body model on random robots (Hypothesis): planar rigid, spatial point mass,
spatial rigid. Every reached answer re-checks; IK -> DK returns the pose; DK -> IK with the DK's
own lengths is never unreachable; 'max' is never worse than 'sum' in max Lambda."""
from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, event, given
from hypothesis import strategies as st

from cdpm_nlp.model.robot import Cable, Robot

from cdpm_nlp.model.rotations import rotation
from cdpm_nlp.statics.verify import check
from cdpm_nlp.direct.pose import BodyDirect
from cdpm_nlp.inverse.pose import BodyInverse
from cdpm_nlp.model.settings import InverseSettings


@st.composite
def robots(draw):
    """(robot, target position, angles or None) with the target under the anchors."""
    kind = draw(st.sampled_from(["planar-rigid", "spatial-point", "spatial-rigid"]))
    EA = draw(st.sampled_from([1e4, 1e5, 1e6, 1e7]))
    m = draw(st.sampled_from([0.01, 0.1, 0.5]))
    M = draw(st.sampled_from([1.0, 10.0, 50.0]))
    size = draw(st.sampled_from([2.0, 10.0, 40.0]))
    jit = draw(st.lists(st.floats(-0.1, 0.1), min_size=24, max_size=24))
    if kind == "planar-rigid":
        n = draw(st.integers(3, 4))
        xs = [0.0, size, 0.1 * size, 0.9 * size][:n]
        ys = [size * 0.6, size * 0.6, size * (0.6 + 0.2), size * (0.6 + 0.2)][:n]
        b = [(-0.05 * size, 0.02 * size), (0.05 * size, 0.02 * size), (0.04 * size, 0.02 * size),
             (-0.04 * size, 0.02 * size)][:n]
        cables = [Cable((x + jit[k] * size, y + jit[k + 4] * size), EA, m, attachment=b[k]) for k, (x, y) in enumerate(zip(xs, ys))]
        robot = Robot(tuple(cables), M, center_of_mass=(0.0, -0.02 * size))
        target = np.array([size * (0.5 + jit[8]), size * (0.3 + jit[9])])
        ang = np.radians([20 * jit[10]])
    else:
        n = draw(st.integers(3, 6)) if kind == "spatial-point" else 8
        phis = [2 * math.pi * k / n + jit[k] for k in range(n)]
        anchors = [(size * math.cos(p), size * math.sin(p), size * (0.7 + jit[k + 8])) for k, p in enumerate(phis)]
        if kind == "spatial-point":
            cables = [Cable(a, EA, m) for a in anchors]
            robot = Robot(tuple(cables), M)
            ang = None
        else:  # CoGiRo-like crossing pairs on a cube of a tenth of the size
            c = 0.05 * size
            corners = [(-c, -c), (c, -c), (c, c), (-c, c)]
            att = [(*corners[(k // 2 + 2) % 4], c * (k % 2) * 2) for k in range(8)]
            anchors = [(size * sx, size * sy, size * 0.7) for sx, sy in
                       [(-1, -0.8), (-0.8, -1), (1, -0.8), (0.8, -1), (1, 0.8), (0.8, 1), (-1, 0.8), (-0.8, 1)]]
            anchors = [(x + jit[k] * size, y + jit[k + 8] * size, z) for k, (x, y, z) in enumerate(anchors)]
            cables = [Cable(a, EA, m, attachment=b) for a, b in zip(anchors, att)]
            robot = Robot(tuple(cables), M, center_of_mass=(0.0, 0.0, 0.5 * c))
            ang = np.radians([5 * jit[16], 5 * jit[17], 20 * jit[18]])
        target = np.array([0.3 * size * jit[19] * 5, 0.3 * size * jit[20] * 5, size * (0.3 + jit[21])])
    return robot, target, ang


def _recheck(robot, res) -> None:
    v = check(robot, res.position, res.angles, [c.h for c in res.cables], [c.V for c in res.cables],
              [c.L0 for c in res.cables])
    assert v.max_position_error <= max(1e-9, 1e-12 * robot.span)
    assert v.equilibrium_error <= 1e-9 and v.moment_error <= 1e-9
    P = robot.attachment_world(res.position, res.angles)
    np.testing.assert_allclose([c.attachment_world for c in res.cables], P, atol=1e-12 * robot.span)


@given(case=robots())
def test_reached_answers_check_and_round_trip(case):
    robot, target, ang = case
    res = BodyInverse(robot).solve(target, ang)
    event(f"{robot.platform}-{robot.dim}d: {res.status.value}")
    if not res.reached:
        assert res.status.value in ("unreachable", "failed") and res.reason
        return
    _recheck(robot, res)
    dk = BodyDirect(robot).solve([c.L0 for c in res.cables], start=(target, res.angles))
    assert dk.solved
    np.testing.assert_allclose(dk.position, target, atol=1e-8)
    if robot.rigid:
        np.testing.assert_allclose(rotation(dk.angles, robot.dim), rotation(res.angles, robot.dim), atol=1e-8)
    mx = BodyInverse(robot).solve(target, ang, objective="max")
    assert mx.reached
    _recheck(robot, mx)
    assert mx.aspect_ratios.max() <= res.aspect_ratios.max() * (1 + 1e-9)


@given(case=robots(), lam=st.sampled_from([1.0005, 1.005, 1.05]))
def test_dk_then_ik_with_its_lengths_is_never_unreachable(case, lam):
    robot, target, ang = case
    angles = np.zeros(robot.n_angles) if ang is None else ang
    L0 = lam * np.linalg.norm(robot.attachment_world(target, angles) - robot.anchors, axis=1)
    dk = BodyDirect(robot).solve(L0, start=(target, angles))
    assume(dk.solved and dk.stable)
    s = InverseSettings(lambda_max=float(max(c.aspect_ratio for c in dk.cables)) * (1 + 1e-6), min_tension_ratio=0.0)
    tmax = max(max(c.tension_end, c.tension_anchor) / robot.EA[i] for i, c in enumerate(dk.cables))
    assume(tmax < s.max_strain)  # the DK's own solution is then a witness within every bound
    free = robot.orientation_from_equilibrium
    res = BodyInverse(robot, s).solve(dk.position, None if free else dk.angles)
    event(f"{robot.platform}-{robot.dim}d: {res.status.value}")
    assert res.status.value != "unreachable", res.reason
    if res.reached:
        _recheck(robot, res)
