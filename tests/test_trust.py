"""Verdicts that must be right (issue: trust), and the API's rough edges.

Each test here failed on the solver before the folded vertical branch, the global scan of the
solution family, the cap on the higher end's tension and the 1-based ``fixed`` convention.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from cdpm_nlp import Cable, DirectSolver, InverseSettings, InverseSolver, Robot, UsageError
from cdpm_nlp.compiled.status import IKStatus
from cdpm_nlp.statics.verify import cable_ends

# The reproducer: cable 2 hangs on its anchor's vertical, folded (its lowest point below the
# end-effector, which it pulls down). Its DK lengths put the end-effector on the target.
AUDIT_EA, AUDIT_M = 3370933.7333459426, 0.5036936117307781
AUDIT = Robot(tuple(Cable(a, AUDIT_EA, AUDIT_M) for a in
                    [(0.0, -0.04222905576932135), (1.2000880227346782, 0.029244605976620132),
                     (5.103326198516801, 0.09016627912433535)]), 0.03855769207156844)
AUDIT_TARGET = (1.2000880227346782, -3.4725889053424153)
AUDIT_L0 = np.array([3.6501280818592075, 4.469242419607345, 6.744692695649661])


def _frame(tmax=None) -> Robot:
    """4 steel cables at the corners of a 10 m x 5 m frame, 20 kg payload (anchors below it too)."""
    return Robot(tuple(Cable(a, 2e6, 0.5, tmax) for a in [(0.0, 0.0), (10.0, 0.0), (10.0, 5.0), (0.0, 5.0)]), 20.0)


def test_reproducer_folded_vertical_cable_is_reached():
    dk = DirectSolver(AUDIT).solve(AUDIT_L0)
    assert dk.solved and np.hypot(*(dk.position - AUDIT_TARGET)) < 1e-9
    lam_dk = float(np.max(AUDIT_L0 / np.hypot(*(np.asarray(AUDIT_TARGET) - AUDIT.anchors).T)))
    assert dk.cables[1].V - AUDIT.weight_per_length[1] * dk.cables[1].L0 < 0  # cable 2 pulls down
    for objective in ("sum", "max"):
        r = InverseSolver(AUDIT, InverseSettings(lambda_max=1.3)).solve(AUDIT_TARGET, objective=objective)
        assert r.reached, r.reason
        assert r.required_lambda <= lam_dk * (1 + 1e-9)  # the DK witness bounds Lambda* from above
        ends = cable_ends(AUDIT, *r.raw)
        assert np.max(np.hypot(*(ends - AUDIT_TARGET).T)) < 1e-9


def test_reproducer_required_lambda_is_the_folded_one():
    """Below the witness's 1.2763, not the hanging branch's 1.34067 of the old verdict."""
    r = InverseSolver(AUDIT, InverseSettings(lambda_max=1.1)).solve(AUDIT_TARGET)
    assert r.status is IKStatus.UNREACHABLE
    assert r.required_lambda < 1.2763 and r.required_lambda > 1.1


def test_outer_vertical_edge_gets_a_verdict(csa):
    """Within 2e-4 m of the outer anchor's vertical: was 'failed' (IPOPT locally infeasible)."""
    r = InverseSolver(csa.robot, csa.inverse).solve((1.9998020984972107, -1.0897239482819896))
    assert r.status is IKStatus.UNREACHABLE
    assert r.required_lambda is not None and r.required_lambda > 10
    again = InverseSolver(csa.robot, csa.inverse).solve((1.9998020984972107, -1.0897239482819896),
                                                        lambda_max=r.required_lambda * (1 + 1e-6))
    assert again.reached, again.reason


@pytest.mark.parametrize("target", [(3.0, 1.0), (5.0, 2.5), (8.0, 4.0)])
def test_max_tension_caps_the_largest_tension_along_the_cable(target):
    """Rough edge 6: with anchors below the end-effector the largest tension is at its end; the
    cap holds there too (was 1004.9 N at the end under a 1000 N cap at (3, 1))."""
    r = InverseSolver(_frame(1000.0)).solve(target, objective="sum")
    assert r.reached, r.reason
    for c in r.cables:
        assert max(c.tension_anchor, c.tension_end) <= 1000.0 * (1 + 1e-9)
    assert any("max_tension" in a for a in r.active)


def test_answer_at_the_default_strain_cap_reports_it():
    """Rough edge 7: an answer at L0 = l/(1 + max_strain) reports every active bound."""
    r = InverseSolver(_frame()).solve((3.0, 1.0), objective="sum")
    assert r.reached, r.reason
    capped = [i for i, c in enumerate(r.cables, 1)
              if max(c.tension_anchor, c.tension_end) >= 0.01 * 2e6 * (1 - 1e-7)
              or c.aspect_ratio <= (1 / 1.01) * (1 + 1e-7)]
    assert capped, "pinned case: no cable at the cap any more; pick another target"
    for i in capped:
        assert any(a.startswith(f"cable {i}:") for a in r.active), r.active


def test_fixed_takes_cable_numbers_from_1(csb):
    """Rough edge 10: one convention (numbers from 1, as the CLI and YAML), clear errors."""
    ik = InverseSolver(csb.robot, csb.inverse)
    base = ik.solve((0.9, -1.3), required=False)
    lam = float(base.aspect_ratios[2]) + 1e-3
    as_map = ik.solve((0.9, -1.3), fixed={3: lam}, required=False)
    as_pairs = ik.solve((0.9, -1.3), fixed=[(3, lam)], required=False)
    assert as_map.reached and as_pairs.reached
    assert as_map.aspect_ratios[2] == pytest.approx(lam, abs=1e-12)
    assert as_map.to_dict()["fixed"] == {"3": lam}
    with pytest.raises(UsageError, match=r"1\.\.4"):
        ik.solve((0.9, -1.3), fixed={0: 1.0})
    with pytest.raises(UsageError, match="mapping"):
        ik.solve((0.9, -1.3), fixed=3)
    with pytest.raises(UsageError, match="finite number > 0"):
        ik.solve((0.9, -1.3), fixed={1: "a"})


def test_more_fixes_than_n_minus_2_is_a_clear_error(csa):
    """Rough edge 4 (API side): no raw CasADi 'overconstrained' warning, a UsageError saying how many."""
    with pytest.raises(UsageError, match=r"at most n - 2 = 1"):
        InverseSolver(csa.robot, csa.inverse).solve((1.0, -1.0), fixed={1: 1.01, 2: 1.01})


def test_dk_lengths_are_never_unreachable_near_verticals():
    """DK -> IK with the DK's own lengths, targets on and near an inner anchor's vertical: never
    'unreachable' at a Lambda_max above their Lambda, and Lambda* no larger than theirs."""
    ds = DirectSolver(AUDIT)
    for dl in (0.0, 0.05, 0.3, 0.8):
        L0 = AUDIT_L0 + np.array([0.0, dl, -0.4 * dl])
        dk = ds.solve(L0)
        if not dk.solved:
            continue
        l = np.hypot(*(dk.position - AUDIT.anchors).T)
        lam = float(np.max(L0 / l))
        te = np.array([c.tension_end for c in dk.cables])
        if np.any(te < 1e-3 * AUDIT.weight):
            continue  # below the default minimum end tension: not a feasible IK point
        r = InverseSolver(AUDIT, InverseSettings(lambda_max=lam * (1 + 1e-6))).solve(dk.position)
        assert r.status is not IKStatus.UNREACHABLE, (dl, r.reason)
        if r.reached and r.required_lambda is not None:
            assert r.required_lambda <= lam * (1 + 1e-9)


def test_global_search_setting_is_validated():
    from cdpm_nlp import ScenarioError

    with pytest.raises(ScenarioError, match="global_search"):
        InverseSettings(global_search="sometimes")
    assert math.isfinite(InverseSettings(global_search="never").lambda_max)


def _random_robot(rng, n: int) -> Robot:
    span = 10 ** rng.uniform(-0.3, 1.7)
    xs = np.sort(rng.uniform(0, 1, n)) * span
    xs[0], xs[-1] = 0.0, span
    ys = rng.uniform(-0.3, 0.3, n) * span
    cables = tuple(Cable((float(x), float(y)), float(10 ** rng.uniform(3, 7)), float(10 ** rng.uniform(-4, 0.3)))
                   for x, y in zip(xs, ys))
    return Robot(cables, float(10 ** rng.uniform(-2, 2)))


def test_lone_cable_proof_never_excludes_a_dk_equilibrium():
    """Soundness of reachability.lone_cable_proof: a DK equilibrium is a solution, so no proof may
    exclude its own Lambda (with its own tensions inside the bounds). Targets near a lone cable's
    vertical are made by giving that cable a length close to its vertical drop."""
    from cdpm_nlp.inverse.proofs import lone_cable_proof

    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(300):
        n = int(rng.integers(3, 6))
        robot = _random_robot(rng, n)
        k = int(rng.choice([0, n - 1]))
        trial = np.array([robot.anchors[k, 0] + (1 if k == 0 else -1) * 10 ** rng.uniform(-6, -1) * robot.span,
                          robot.anchors[:, 1].min() - rng.uniform(0.05, 1.5) * robot.span])
        L0 = np.hypot(*(trial - robot.anchors).T) * rng.uniform(0.999, 1.3, n)
        dk = DirectSolver(robot).solve(L0, trial=tuple(trial))
        if not dk.solved:
            continue
        p = dk.position
        d = p - robot.anchors
        if not ((d[:, 0] < 0).sum() == 1 or (d[:, 0] > 0).sum() == 1):
            continue
        lam = float(np.max(L0 / np.hypot(*d.T)))
        te = np.array([c.tension_end for c in dk.cables])
        checked += 1
        assert lone_cable_proof(robot, p, 0.999 * te, np.full(n, np.inf), lam * (1 + 1e-9)) is None, (robot, p)
    assert checked >= 100
