"""Paths that never jump unannounced (issue 25): along a path every sample is the one-off optimum of
its pose, a closed path comes back to its first lengths, the exact rates agree with the reported
lengths, and where the optimum itself jumps the run says where, by how much and at what winch rate
(``paths.seams``); the branch check has no false alarm on a fast smooth path."""
from __future__ import annotations

import math

import numpy as np
import pytest

from cdpm_nlp import InverseSolver
from cdpm_nlp.model.paths import PathSamples
from cdpm_nlp.model.scenario import load_scenario
from cdpm_nlp.paths import solve_path
from cdpm_nlp.paths.run import JUMP_FLOOR_M, _branch_check, branch_check
from cdpm_nlp.paths.seams import objective_values

from .conftest import SCENARIOS

RATE_REL = 1e-3  # reported dL0/dt against finite differences of the reported lengths, smooth steps
VALUE_REL = 1e-6  # a sample against the one-off optimum of its pose


def _closed(rate: float, T: float, x, y) -> PathSamples:
    """Samples at ``rate`` [Hz] over one period T [s] of (x(t), y(t)) (callables of t and their
    derivatives: (f, df)), the last sample exactly the first."""
    t = np.arange(int(round(T * rate)) + 1) / rate
    p = np.column_stack([x[0](t), y[0](t)])
    p[-1] = p[0]
    return PathSamples(t, p, np.column_stack([x[1](t), y[1](t)]))


def _circle(rate, T, centre, radius):
    w = 2 * math.pi / T
    return _closed(rate, T, (lambda t: centre[0] + radius * np.cos(w * t), lambda t: -radius * w * np.sin(w * t)),
                   (lambda t: centre[1] + radius * np.sin(w * t), lambda t: radius * w * np.cos(w * t)))


def _across(rate, T, centre_x, half, y):
    """There and back along x about ``centre_x`` (a cosine in time: at rest at both ends, smooth),
    passing exactly through x = centre_x at t = T/4 and 3T/4."""
    w = 2 * math.pi / T
    return _closed(rate, T, (lambda t: centre_x - half * np.cos(w * t), lambda t: half * w * np.sin(w * t)),
                   (lambda t: np.full(t.shape, y), lambda t: np.zeros(t.shape)))


def _values(run) -> np.ndarray:
    return objective_values(run.objective, run.lam, run.tension_end, run.tension_anchor)


def _jump_samples(run) -> set:
    return {j["sample"] for j in run.jumps}


def _rate_errors(run) -> np.ndarray:
    """Per sample k: |r_k - D L0_k| / max|r_k| with D the five-point central difference of the
    reported lengths (exact to O(dt^4), so that what is measured is the rates' error, not the
    stencil's); NaN where a rate in the stencil is undefined or the stencil spans a re-walked step
    (a kink: ``joined``) or a jump."""
    K = run.status.size
    t, L, r = run.t, run.L0, run.rate
    bad = run.joined.copy()
    for k in _jump_samples(run):
        bad[k] = True
    err = np.full(K, np.nan)
    top = float(np.max(np.linalg.norm(run.samples.velocity, axis=1)))
    for k in range(2, K - 2):
        if bad[k - 1:k + 3].any() or not np.all(np.isfinite(r[k - 2:k + 3])):
            continue
        dt = t[k + 1] - t[k]
        if not np.allclose(np.diff(t[k - 2:k + 3]), dt, rtol=1e-9, atol=0):
            continue
        speed = float(np.linalg.norm(run.samples.velocity[k]))
        if speed < 0.05 * top:  # (next to a stop every rate is near 0: no relative error)
            continue
        d = (-L[k + 2] + 8 * L[k + 1] - 8 * L[k - 1] + L[k - 2]) / (12 * dt)
        err[k] = np.max(np.abs(r[k] - d)) / max(float(np.max(np.abs(r[k]))), speed)
    return err


def _check_common(run, closure=True, rates=True, smooth_share=0.8):
    K = run.status.size
    assert run.counts["reached"] == K
    if closure:
        np.testing.assert_array_equal(run.position[-1], run.position[0])
        assert np.max(np.abs(run.L0[-1] - run.L0[0])) <= 1e-9
    # every step is explained: checked by the rule and passed, re-walked (joined) or an announced jump
    assert run.unchecked.size == 0
    assert all(f.get("unavoidable") for f in run.flagged)
    assert {f["sample"] for f in run.flagged} == _jump_samples(run)
    if not rates:
        return
    err = _rate_errors(run)
    assert np.sum(np.isfinite(err)) >= smooth_share * K  # smooth almost everywhere ...
    assert np.nanmax(err) <= RATE_REL  # ... and there the rates agree with the lengths


def _check_planar_optimal(sc, run, ks):
    ik = InverseSolver(sc.robot, sc.inverse)
    v = _values(run)
    for k in sorted(set(ks)):
        one = ik.solve(run.position[k], objective=run.objective)  # a one-off solve, as `ik` does
        assert one.reached
        best = float(objective_values(run.objective, one.aspect_ratios[None],
                                      np.array([[c.tension_end for c in one.cables]]),
                                      np.array([[c.tension_anchor for c in one.cables]]))[0])
        assert v[k] <= best + VALUE_REL * abs(best), (k, v[k], best)


def _python_samples(run, every):
    """Samples to hold against the one-off: every ``every``-th, and those the Python chain solved
    (where the C step stopped: near a vertical or a tension floor, or at a seam), thinned."""
    py = [k for k, m in enumerate(run.method) if m != "c-newton"]
    return list(range(0, run.status.size, every)) + py[::max(len(py) // 5, 1)]


@pytest.fixture(scope="module")
def csb_sc():
    return load_scenario(SCENARIOS / "csb.yaml")


def test_csb_circle_stays_on_the_optimum_and_closes(csb_sc):
    """(a) The 4 s circle of radius 0.3 m around (1.0, -1.2), at 50 Hz (the C step runs, >= 200
    samples): cable 3 reaches its tension floor near t = 3.6 s, where the warm chain used to jump
    by about 90 mm to a slack branch and stay there (no closure)."""
    run = solve_path(csb_sc, _circle(50.0, 4.0, (1.0, -1.2), 0.3), sag_cost=False)
    _check_common(run)
    assert run.jumps == []  # the optimum is continuous along this circle
    dt = np.diff(run.t)[:, None]
    assert np.max(np.abs(np.diff(run.L0, axis=0)) / dt) <= 2 * np.nanmax(np.abs(run.rate))
    _check_planar_optimal(csb_sc, run, _python_samples(run, 50) + [181, 182])


def test_csb_line_through_an_anchor_vertical(csb_sc):
    """(b) There and back along y = -1.4 through anchor 3's vertical (x = 1.25) in 8 s at 100 Hz, with
    samples exactly on it: the warm chain used to jump there by 95 mm to a slack branch (and back)."""
    s = _across(100.0, 8.0, 1.25, 0.35, -1.4)
    on = np.flatnonzero(s.position[:, 0] == csb_sc.robot.anchors[2, 0])
    assert on.size >= 2  # samples land exactly on the vertical
    run = solve_path(csb_sc, s, sag_cost=False)
    _check_common(run)
    assert run.jumps == []
    dt = np.diff(run.t)[:, None]
    assert np.max(np.abs(np.diff(run.L0, axis=0)) / dt) <= 2 * np.nanmax(np.abs(run.rate))
    near = [int(k) + d for k in on for d in (-1, 0)]
    _check_planar_optimal(csb_sc, run, _python_samples(run, 100) + near)


def test_rigid_platform_tension_path_announces_its_jumps():
    """(c) planar_rigid4 with the 'tension' objective, there and back through x = 2 m, the frame's
    symmetry line: there the least-tension distribution moves from one lower cable's slack to the
    other's, a jump of about 0.22 m that no winch can follow. Both steps at each crossing are
    announced with their size and required rate, every other step is smooth, every sample is no
    worse than a one-off solve, and the path closes."""
    from cdpm_nlp.inverse.pose import BodyInverse

    sc = load_scenario(SCENARIOS / "planar_rigid4.yaml")
    s = _across(50.0, 2.0, 2.0, 0.3, 1.5)  # samples exactly at x = 2 (t = 0.5 s, 1.5 s)
    run = solve_path(sc, s, objective="tension", sag_cost=False)
    _check_common(run, smooth_share=0.4)  # (many steps re-walked: the distribution changes fast near x = 2)
    crossings = [k for k in range(1, s.t.size) if (s.position[k - 1, 0] - 2.0) * (s.position[k, 0] - 2.0) <= 0]
    assert run.jumps and {j["sample"] for j in run.jumps} <= set(crossings) | {k + 1 for k in crossings}
    for j in run.jumps:
        dt = j["to_t_s"] - j["from_t_s"]
        assert j["from_t_s"] <= j["at_t_s"][0] <= j["at_t_s"][1] <= j["to_t_s"]
        assert max(abs(x) for x in j["jump_m"]) > 0.1
        np.testing.assert_allclose(j["required_rate_m_per_s"], np.array(j["jump_m"]) / dt, rtol=1e-12)
    # into and out of the symmetric answer at x = 2 on the way out, and the mirror on the way back
    # (the warm chain flagged one step of each pair, and reported a rate of 2500 m/s at x = 2)
    assert len(run.jumps) == 4
    isolated = [j["isolated_sample_t_s"] for j in run.jumps if "isolated_sample_t_s" in j]
    np.testing.assert_allclose(isolated, [0.5, 1.5])
    assert np.all(np.isnan(run.rate[[25, 75]])) and np.nanmax(np.abs(run.rate)) < 10.0
    solver = BodyInverse(sc.robot, sc.inverse, compiled=True)
    v = _values(run)
    ks = set(range(0, s.t.size, 20)) | {j["sample"] for j in run.jumps} | {j["sample"] - 1 for j in run.jumps}
    for k in sorted(ks):
        one = solver.solve(s.position[k], None, objective="tension")
        assert one.reached
        c = one.cables
        best = float(objective_values("tension", one.aspect_ratios[None], np.array([[x.tension_end for x in c]]),
                                      np.array([[x.tension_anchor for x in c]]))[0])
        assert v[k] <= best + VALUE_REL * abs(best), (k, v[k], best)


def test_branch_check_scales_with_the_path_and_still_sees_a_jump():
    """(d) Straight-cable lengths along a fast circle (2 m/s, radius 0.2 m, 100 Hz) with their exact
    rates: the smooth O(dt^3) residual of the trapezoid rule exceeds the 1 um floor, and the step is
    still smooth (not flagged, not re-walked); a 0.1 mm jump added to one step is not smooth, a 5 cm
    one is flagged by the rule itself."""
    anchors = np.array([[0.0, 0.0], [0.5, -0.1], [1.25, 0.25], [2.0, 0.15]])
    T, R, dt = 0.6, 0.2, 0.01
    w = 2 * math.pi / T
    t = np.arange(0, T + dt / 2, dt)
    p = np.column_stack([1.0 + R * np.cos(w * t), -1.2 + R * np.sin(w * t)])
    v = np.column_stack([-R * w * np.sin(w * t), R * w * np.cos(w * t)])
    d = p[:, None, :] - anchors[None]
    L = np.linalg.norm(d, axis=2)
    r = np.einsum("kij,kj->ki", d, v) / L
    resid = [branch_check(dt, L[k] - L[k - 1], r[k - 1], r[k])[1] for k in range(1, t.size)]
    assert np.max(np.abs(resid)) > JUMP_FLOOR_M  # the old fixed floor would call this smooth path not smooth
    checks = [_branch_check(dt, L[k] - L[k - 1], r[k - 1], r[k], np.fmin(L[k], L[k - 1]), v[k - 1], v[k])
              for k in range(1, t.size)]
    assert not any(c[0] for c in checks) and all(c[3] for c in checks)  # no flag, every step smooth
    k = 30
    for size, flagged in ((1e-4, False), (5e-2, True)):
        jumped = L[k] + np.array([0.0, size, 0.0, 0.0])
        flag, _, _, smooth = _branch_check(dt, jumped - L[k - 1], r[k - 1], r[k], np.fmin(jumped, L[k - 1]),
                                           v[k - 1], v[k])
        # a 0.1 mm jump is not smooth (the trackers re-walk it, paths.seams); 5 cm break even the kink rule
        assert not smooth and flag == flagged


def test_a_fast_smooth_path_raises_no_alarm(csb_sc):
    """(d) The solver's own lengths along the same fast circle on CSB: no step flagged, no jump."""
    run = solve_path(csb_sc, _circle(100.0, 0.6, (1.0, -1.2), 0.2), sag_cost=False)
    _check_common(run, rates=False)  # (2 cm steps on a 0.2 m circle: finite differences are 1e-3 off)
    assert run.flagged == [] and run.jumps == []


@pytest.mark.slow
def test_csb_circle_at_100_hz(csb_sc):
    """(a) at the rate of the issue's measurement (401 samples)."""
    run = solve_path(csb_sc, _circle(100.0, 4.0, (1.0, -1.2), 0.3), sag_cost=False)
    _check_common(run)
    assert run.jumps == []
    _check_planar_optimal(csb_sc, run, _python_samples(run, 80) + [361, 362, 363, 364])


def test_local_only_paths_make_no_rival_scan(csb_sc, monkeypatch):
    """``global_search: never`` (local solves only): the path follows its branch without polishing
    rival branches, and every sample it reports is still verified and reached."""
    from dataclasses import replace

    from cdpm_nlp.paths.rivals import Rivals

    calls = []
    monkeypatch.setattr(Rivals, "_polished", lambda self, *a: calls.append(a) or [])
    samples = _circle(50.0, 4.0, (1.0, -1.2), 0.3)
    default = solve_path(csb_sc, samples, sag_cost=False)
    assert calls, "the default path scans rival branches where a sample is risky (else this test proves nothing)"
    calls.clear()
    local = solve_path(replace(csb_sc, inverse=replace(csb_sc.inverse, global_search="never")), samples,
                       sag_cost=False)
    assert not calls
    assert local.counts.get("reached") == len(samples.t) == default.counts.get("reached")
