"""Trustworthy IK verdicts beyond the paper's case (issue 25), on the failure classes found by
``benchmarks/audit_verdicts.py``: targets on an edge of the anchors' footprint or on a corner
anchor's vertical (above or below the platform), where only pulls with some cable at H = 0 would
balance the platform (no lengths give them: 'unreachable', proved, not 'failed'); and a CoGiRo-like
pose high under the anchors with a sag bound below 1, met only by pretensioned (stretched) cables,
which no start reached (verdict 'failed', then 'unreachable': both wrong)."""
import numpy as np
import pytest

from cdpm_nlp import InverseSettings, InverseSolver
from cdpm_nlp.direct.pose import BodyDirect
from cdpm_nlp.inverse.pose_balance import strict_balance_proof
from cdpm_nlp.inverse.pose_proofs import cone_of_chords
from cdpm_nlp.model.robot import Cable, Robot
from cdpm_nlp.statics.verify import check, position_tol

OBJECTIVES = ("sum", "max", "tension")
SETTINGS = InverseSettings(lambda_max=1.1, max_strain=1.0)


def verdicts(robot, position, orientation=None):
    ik = InverseSolver(robot, SETTINGS)
    return {o: ik.solve(position, orientation, objective=o) for o in OBJECTIVES}


def square_point_mass():
    anchors = [(-2.0, -2.0, 3.0), (2.0, -2.0, 3.0), (2.0, 2.0, 3.0), (-2.0, 2.0, 3.0)]
    return Robot(tuple(Cable(a, 1e6, 0.05) for a in anchors), 5.0, name="square4")

POSE = ((-0.865975035732682, -0.07078910899710761, 3.3826453866478867),
        (0.0769254286219547, -0.04596457223087419, -0.08230654736513905))  # the audit's target (the witness)


def test_point_mass_on_a_footprint_edge_is_proved_unreachable():
    robot = square_point_mass()
    edge = (0.7, -2.0, 1.0)  # on the line between anchors 1 and 2: cables 3 and 4 pull to +y, nothing to -y
    assert cone_of_chords(robot, edge) is None  # the closed cone (H >= 0) balances it, with H3 = H4 = 0
    assert strict_balance_proof(robot, edge) is not None
    res = verdicts(robot, edge)
    assert {r.status.value for r in res.values()} == {"unreachable"}, {o: r.reason for o, r in res.items()}
    assert all("Farkas" in r.proof for r in res.values())
    inside = (0.7, -1.9, 1.0)  # strictly inside: balanced with every H > 0, so no claim
    assert strict_balance_proof(robot, inside) is None
    ik = InverseSolver(robot, SETTINGS)
    got = ik.solve(inside)
    assert got.status.value != "unreachable" or "Farkas" not in got.proof
    centre = ik.solve((0.3, 0.2, 1.0))
    assert centre.reached and centre.verification.ok(position_tol(robot))
    near = ik.solve((0.7, -1.5, 1.0))
    assert near.reached
    warm = ik.solve(edge, warm=near)  # a warm solve (paths, sweeps) proves it after its seeded solve
    assert warm.status.value == "unreachable" and "Farkas" in warm.proof


@pytest.mark.parametrize("anchors", [[(-2.0, 3.0), (-1.0, 0.2), (2.0, 3.0), (1.5, 0.1)],
                                     [(-2.0, 3.0), (-1.0, 3.2), (2.0, 3.0), (1.5, 0.1)]])
def test_rigid_platform_on_a_corner_anchors_vertical_is_proved_unreachable(anchors):
    """Planar rigid platform, some cables anchored below it; attachment 1 straight below its anchor,
    the footprint's left corner, on the vertical through the centre of mass: cable 1 alone could
    carry the weight, but every other cable reaches its attachment off its vertical, so it pulls
    to +x with H > 0, and nothing pulls back (the closed cone balances it with H = 0 for them)."""
    att = [(0.0, 0.05), (-0.1, 0.0), (0.1, 0.05), (0.1, 0.0)]
    robot = Robot(tuple(Cable(a, 2e5, 0.3, attachment=b) for a, b in zip(anchors, att)), 4.0,
                  center_of_mass=(0.0, 0.02), name="corner-vertical")
    pos = (-2.0, 1.5)
    P = robot.attachment_world(pos, [0.0])
    assert abs(P[0, 0] - anchors[0][0]) < 1e-12 and np.all(P[1:, 0] < robot.anchors[1:, 0])
    res = verdicts(robot, pos, [0.0])
    assert {r.status.value for r in res.values()} == {"unreachable"}, {o: r.reason for o, r in res.items()}
    assert all("Farkas" in r.proof for r in res.values())
    beside = (-1.99, 1.5)  # cable 1 off its vertical, pulling to -x: the strict balance exists, no claim
    assert strict_balance_proof(robot, beside, [0.0]) is None


C = 0.15829057417053327
Z = 0.31658114834106654
COGIRO = [((-2.1950225159241765, -1.4650896083783427), (C, -0.09204279775637243, 0.0)),
          ((-2.1239569237310554, -1.4750134257781076), (C, -0.0654985476571775, Z)),
          ((-2.1334119082487994, 1.38776038925557), (C, 0.14312491552041356, 0.0)),
          ((-2.095239341912707, 1.3973277256905623), (C, 0.10234464170425478, Z)),
          ((2.0718683634962436, 1.4370461702801474), (-C, 0.06824770990585471, 0.0)),
          ((2.2175504874748864, 1.4564109260113174), (-C, 0.1581935483587186, Z)),
          ((2.1017355063349363, -1.5191776512157273), (-C, -0.10719745117742441, 0.0)),
          ((2.086412885748768, -1.4413319183152453), (-C, -0.10435601031016009, Z))]
L0 = [1.9850508465669043, 1.9301071761446307, 1.9767789781123888, 1.9669271532904964, 3.416664726877654,
      3.546804403990142, 3.42829865409506, 3.3771927180012016]

POSE = ((-0.865975035732682, -0.07078910899710761, 3.3826453866478867),
        (0.0769254286219547, -0.04596457223087419, -0.08230654736513905))  # the audit's target (the witness)


def test_a_cogiro_like_pose_high_under_the_anchors_is_reached_below_lambda_one():
    robot = Robot(tuple(Cable((x, y, 3.6807333987595925), 2499675.0026575085, 0.025261842697235866, attachment=b)
                        for (x, y), b in COGIRO), 7.083676062554198, center_of_mass=(0.0, 0.0, Z / 4),
                  name="audit-cogiro-3")
    # the witness: the DK equilibrium of these lengths (re-verified independently)
    dk = BodyDirect(robot).solve(L0, start=((-0.866, -0.0708, 3.3826), (0.0769, -0.0460, -0.0823)))
    h = np.array([c.h for c in dk.cables])
    V = np.array([c.V for c in dk.cables])
    assert dk.solved and check(robot, dk.position, dk.angles, h, V, L0).ok(position_tol(robot))
    lam_w = float(np.max(L0 / np.linalg.norm(robot.attachment_world(dk.position, dk.angles) - robot.anchors, axis=1)))
    assert min(c.tension_end for c in dk.cables) > 1e-3 * robot.weight
    # below Lambda = 1 only stretched cables meet the bound: the pretensioned start reaches it (before it,
    # every start had Lambda >= 1 and the verdict was 'unreachable, needs Lambda_max >= 0.999948')
    lm = 0.9952781434094355
    ik = InverseSolver(robot, InverseSettings(lambda_max=lm, max_strain=1.0))
    res = {o: ik.solve(POSE[0], np.degrees(POSE[1]), objective=o) for o in OBJECTIVES}
    assert {r.status.value for r in res.values()} == {"reached"}, {o: r.reason for o, r in res.items()}
    for r in res.values():
        assert r.verification.ok(position_tol(robot)) and np.max(r.aspect_ratios) <= lm * (1 + 1e-9)
        assert max(max(c.tension_end, c.tension_anchor) for c in r.cables) <= robot.EA[0] * (1 + 1e-9)
    assert lam_w > lm  # the witness alone does not show it
