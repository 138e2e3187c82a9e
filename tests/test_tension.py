"""The 'tension' objective: minimise sum (T_i / M g)^2, T_i the largest tension along cable i."""
from __future__ import annotations

import numpy as np
import pytest

from cdpm_nlp import Cable, InverseSolver, Robot
from cdpm_nlp.cli.main import main

SUSPENDED = [(0.0, 0.0), (0.5, -0.1), (1.25, 0.25), (2.0, 0.15)]


def _largest(res) -> np.ndarray:
    return np.array([max(c.tension_anchor, c.tension_end) for c in res.cables])


@pytest.mark.parametrize("target", [(1.0, -1.0), (0.7, -0.5), (1.5, -1.8)])
def test_massless_stiff_cables_give_the_minimum_norm_tension_distribution(target):
    """Straight-cable limit: A T = (0, M g) with A the unit vectors toward the anchors; with every
    tension bound inactive the optimum is T = pinv(A) (0, M g)."""
    robot = Robot(tuple(Cable(a, 1e12, 0.0) for a in SUSPENDED), 5.0)
    t = np.asarray(target)
    u = robot.anchors - t
    u /= np.hypot(*u.T)[:, None]
    expected = np.linalg.pinv(u.T) @ np.array([0.0, robot.weight])
    assert np.all(expected > 10 * 1e-3 * robot.weight)  # the bounds are inactive there
    res = InverseSolver(robot).solve(target, objective="tension")
    assert res.reached, res.reason
    np.testing.assert_allclose(_largest(res), expected, rtol=1e-6)


def _frame() -> Robot:
    """4 steel cables at the corners of a 10 m x 5 m frame, 20 kg payload."""
    return Robot(tuple(Cable(a, 2e6, 0.5) for a in [(0.0, 0.0), (10.0, 0.0), (10.0, 5.0), (0.0, 5.0)]), 20.0)


def test_tension_objective_keeps_tensions_near_the_payload_where_sum_hits_the_cap():
    ik = InverseSolver(_frame())
    s = ik.solve((5.0, 2.5), objective="sum")
    t = ik.solve((5.0, 2.5), objective="tension")
    assert s.reached and t.reached
    assert np.max(_largest(s)) >= 0.01 * 2e6 * (1 - 1e-7)  # 'sum' pulls the cables taut, to the cap
    assert s.cap_note() and not t.cap_note()
    assert np.max(_largest(t)) < 0.1 * np.max(_largest(s))
    # no other answer of either run has a smaller tension objective
    w = (_largest(t) / _frame().weight) ** 2
    assert w.sum() <= ((_largest(s) / _frame().weight) ** 2).sum()
    assert np.all(t.aspect_ratios <= 1.1 * (1 + 1e-9))


def test_cli_objective_tension_and_the_cap_note(tmp_path, capsys):
    p = tmp_path / "frame.yaml"
    p.write_text("name: frame\nend_effector: {mass: 20.0}\ncable_defaults: {EA: 2.0e6, mass_per_length: 0.5}\n"
                 "cables:\n  - {anchor: [0.0, 0.0]}\n  - {anchor: [10.0, 0.0]}\n  - {anchor: [10.0, 5.0]}\n"
                 "  - {anchor: [0.0, 5.0]}\n")
    assert main(["ik", str(p), "--target", "5", "2.5", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "note: objective 'sum' put cables at the default tension cap" in out
    assert main(["ik", str(p), "--target", "5", "2.5", "--objective", "tension", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "objective tension" in out and "note:" not in out
