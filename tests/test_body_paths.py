"""Paths for winch control of spatial robots and rigid platforms (body_path, body_rates): exact
rates against finite differences, closed paths, unreachable stretches, the CLI and its files."""
from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from cdpm_nlp.model.robot import Robot
from cdpm_nlp.inverse.pose import BodyInverse
from cdpm_nlp.paths.pose import solve_body_path
from cdpm_nlp.inverse.pose_rates import pose_rates
from cdpm_nlp.model.paths import PathSpec, sample_path
from cdpm_nlp.model.scenario import load_scenario

from .conftest import cli, one_line_error
from .test_body import CRANE, crane, planar_rigid

COGIRO = "scenarios/cogiro8.yaml"


@pytest.mark.parametrize("kind", ["crane", "planar-rigid", "planar-rigid-free", "cogiro"])
@pytest.mark.parametrize("objective", ["sum", "max", "tension"])
def test_exact_rates_match_finite_differences(kind, objective):
    """dL0/dt from the implicit function theorem on the certified optimum against central
    differences of warm solves 10 um either side (and, with a free orientation, the platform's
    own angle rates)."""
    free = kind == "planar-rigid-free"
    if kind == "crane":
        r, p, a, v, w = crane(), np.array([21.0, 17.0, 12.0]), None, np.array([0.3, -0.2, 0.1]), None
    elif kind.startswith("planar-rigid"):
        r, p, v = planar_rigid(), np.array([1.6, 1.2]), np.array([0.1, 0.05])
        a, w = (None, None) if free else (np.radians([3.0]), np.array([0.2]))
    else:
        r, p = load_scenario(COGIRO).robot, np.array([0.5, 0.3, 2.0])
        a, v, w = np.radians([1.0, -2.0, 5.0]), np.array([0.1, -0.2, 0.05]), np.array([0.1, 0.05, -0.2])
    ik = BodyInverse(r)
    res = ik.solve(p, a, objective=objective, free_orientation=free)
    dL0, dang = pose_rates(ik, res, v, w)
    h = 1e-5

    def at(s):
        q = ik.solve(p + s * v, None if a is None else a + s * w, objective=objective, warm=res, free_orientation=free)
        assert q.method == "newton"
        return np.array([c.L0 for c in q.cables]), q.angles

    (Lp, ap), (Lm, am) = at(h), at(-h)
    fd = (Lp - Lm) / (2 * h)
    assert np.max(np.abs(dL0 - fd)) <= 1e-6 * np.max(np.abs(fd)) + 1e-9
    if free:
        np.testing.assert_allclose(dang, (ap - am) / (2 * h), rtol=1e-5, atol=1e-8)
    # a Newton answer's rates come from its own KKT matrix at the solution: the same rates
    rn = ik.solve(p, a, objective=objective, warm=res, free_orientation=free)
    assert rn.method == "newton" and len(rn.duals) == 5
    dL0n, dangn = pose_rates(ik, rn, v, w)
    assert np.max(np.abs(dL0n - dL0)) <= 1e-9 * np.max(np.abs(dL0)) + 1e-12
    np.testing.assert_allclose(dangn, dang, rtol=1e-9, atol=1e-12)


def test_closed_circle_returns_to_its_first_lengths_and_no_step_is_flagged():
    """At 100 Hz (the default rate). At 20 Hz the branch rule flags the two steps holding the
    speed profile's kinks (end of the ramp, start of the braking), where the rate peaks inside the
    step: the rule bounds a kink of L0(t), not of its rate (planar robots alike)."""
    robot = load_scenario(COGIRO).robot
    spec = PathSpec("ring", "circle", 0.5, 1.0, centre=(0.0, 0.0, 2.0), radius=0.5, plane="xz")
    samples = sample_path(spec, 100.0)
    assert np.array_equal(samples.position[0], samples.position[-1])
    assert np.ptp(samples.position[:, 1]) == 0.0 and np.ptp(samples.position[:, 2]) > 0.99  # in the plane xz
    run = solve_body_path(robot, None, samples, spec=spec, sag_cost=False, compiled=False)
    assert run.counts["reached"] == len(samples) and not run.flagged and run.unchecked.size == 0
    assert np.max(np.abs(run.L0[-1] - run.L0[0])) <= 1e-9
    assert sum(m == "newton" for m in run.method) >= len(samples) - 1  # the first: a cold start


def test_an_unreachable_stretch_is_reported_and_the_path_resumes_after_it():
    """A crane path that climbs above the anchors (z = 25 m) and comes back: the samples above
    are unreachable (the cone of chords proves it), reported as one stretch, and the path
    resumes below with the same lengths as a fresh solve there."""
    robot = crane()
    spec = PathSpec("hop", "polyline", 2.0, 4.0, points=((20.0, 20.0, 20.0), (20.0, 20.0, 28.0), (22.0, 20.0, 20.0)))
    samples = sample_path(spec, 10.0)
    run = solve_body_path(robot, None, samples, spec=spec, sag_cost=False, compiled=False)
    st = run.stretches()
    assert len(st) == 1 and st[0]["status"] == "unreachable" and "no Lambda_max reaches it" in st[0]["reason"]
    above = samples.position[:, 2] > 25.0 + 1e-9
    assert np.all(run.status[above] == "unreachable") and run.status[0] == run.status[-1] == "reached"
    last = BodyInverse(robot).solve(samples.position[-1])
    np.testing.assert_allclose(run.L0[-1], [c.L0 for c in last.cables], atol=1e-9)


def test_body_path_cli_writes_its_files_with_orientation_columns(tmp_path, capsys):
    f = tmp_path / "p.csv"
    t = np.linspace(0.0, 0.5, 11)
    rows = ["t,x,y,z,roll_deg,pitch_deg,yaw_deg"] + [f"{s:.17g},{0.2 * s:.17g},0.1,2.0,0.0,0.0,{10 * s:.17g}" for s in t]
    f.write_text("\n".join(rows) + "\n")
    out = tmp_path / "o"
    code, text, err = cli(["path", COGIRO, f, "--out", out, "--json", "--quiet"], capsys)
    assert code == 0, err
    d = json.loads(text)
    assert d["dimension"] == 3 and d["platform"] == "rigid" and d["summary"]["reached"] == 11
    head = (out / "path.csv").read_text().splitlines()
    cols = head[0].split(",")
    assert cols[:7] == ["t_s", "x_m", "y_m", "z_m", "roll_deg", "pitch_deg", "yaw_deg"]
    assert "dL0dt_8_m_per_s" in cols and "sag_error_m" in cols and len(head) == 12
    assert float(head[-1].split(",")[6]) == pytest.approx(5.0)
    assert {"path.json", "report.md", "path_robot.png", "path_rates.png"} <= {p.name for p in out.iterdir()}
    code, text, _ = cli(["path", COGIRO, "dive", "--rate", "5", "--no-sag-cost", "--out", tmp_path / "d", "--quiet"],
                        capsys)
    assert code == 0 and "sag_error_m" not in (tmp_path / "d" / "path.csv").read_text().splitlines()[0]


@pytest.mark.parametrize("args,needle", [
    (["path", "CRANE", "p", "--free-orientation"], "point-mass end-effector has no orientation"),
    (["path", COGIRO, "ring", "--orientation-bound", "5"], "goes with --free-orientation"),
    (["path", COGIRO, "nope"], "no path named 'nope'"),
    (["path", "scenarios/csb.yaml", "ring", "--free-orientation"], "point-mass end-effector has no orientation"),
])
def test_body_path_flags_are_one_line_errors(args, needle, tmp_path, capsys):
    s = tmp_path / "c.yaml"
    s.write_text("name: c\nend_effector: {mass: 30.0}\ncable_defaults: {EA: 1.0e6, mass_per_length: 0.1}\ncables:\n"
                 + "".join(f"  - {{anchor: {list(a)}}}\n" for a in CRANE)
                 + "paths:\n  p: {type: line, from: [20, 20, 10], to: [30, 25, 10], speed: 1, acceleration: 1}\n")
    code, _, err = cli([str(s) if a == "CRANE" else a for a in args], capsys)
    assert code == 2 and one_line_error(err) and needle in err, err


@pytest.mark.parametrize("edit,field", [
    ("ring: {type: circle, centre: [0.0, 0.0], radius: 1.0, speed: 1, acceleration: 1}", "paths.ring.centre"),
    ("ring: {type: circle, centre: [0.0, 0.0, 2.0], radius: 1.0, plane: xx, speed: 1, acceleration: 1}",
     "paths.ring.plane"),
    ("ring: {type: line, from: [0.0, 0.0, 2.0], to: [1.0, 0.0], speed: 1, acceleration: 1}", "paths.ring.to"),
])
def test_malformed_spatial_paths_name_the_field(edit, field, tmp_path, capsys):
    text = open(COGIRO).read().split("paths:")[0] + "paths:\n  " + edit + "\n"
    s = tmp_path / "s.yaml"
    s.write_text(text)
    code, _, err = cli(["validate", s], capsys)
    assert code == 2 and one_line_error(err) and field in err, err


def test_a_planar_circle_takes_no_plane(tmp_path, capsys):
    text = open("scenarios/csb.yaml").read()
    s = tmp_path / "s.yaml"
    s.write_text(text.split("paths:")[0] + "paths:\n  r: {type: circle, centre: [1.0, -1.2], radius: 0.2, plane: xy, "
                 "speed: 0.1, acceleration: 1}\n" if "paths:" in text else text + "paths:\n  r: {type: circle, "
                 "centre: [1.0, -1.2], radius: 0.2, plane: xy, speed: 0.1, acceleration: 1}\n")
    code, _, err = cli(["validate", s], capsys)
    assert code == 2 and one_line_error(err) and "paths.r.plane" in err and "only for spatial" in err


def test_a_rigid_planar_platform_on_two_cables_finds_its_orientation_along_a_path():
    """A planar rigid platform follows a scenario line with its orientation found by the solver."""
    robot = Robot(planar_rigid().cables[:2], 10.0, center_of_mass=(0.0, -0.05))  # two cables: orientation from equilibrium
    spec = PathSpec("l", "line", 0.5, 1.0, points=((1.5, 1.0), (2.5, 1.2)))
    run = solve_body_path(robot, None, sample_path(spec, 20.0), spec=spec, sag_cost=False, compiled=False)
    assert run.free and run.counts["reached"] == len(run.status) and not run.flagged
    assert np.all(np.isfinite(run.angles)) and np.ptp(run.angles) > 0


def test_the_sag_column_of_a_path_equals_one_off_sag_costs():
    """Along a path the straight-cable DK starts from the last two samples' equilibria (a secant
    predictor) and the IK from the last two answers: the same numbers as solves from scratch."""
    from cdpm_nlp.straight.solver import SagCostSolver

    sc = load_scenario(COGIRO)
    spec = PathSpec("segment", "line", 0.5, 2.0, points=((-0.5, 0.2, 1.8), (0.5, -0.1, 2.3)))
    samples = sample_path(spec, 50.0)
    run = solve_body_path(sc.robot, sc.inverse, samples, spec=spec, sag_cost=True, compiled=False)
    assert run.counts["reached"] == len(samples)
    one = SagCostSolver(sc.robot, sc.inverse)
    ik = BodyInverse(sc.robot, sc.inverse)
    for k in (2, len(samples) // 2, len(samples) - 1):
        p = samples.position[k]
        assert abs(one.at(p)[0].error - run.sag_error[k]) <= 1e-9
        L0 = [c.L0 for c in ik.solve(p).cables]
        assert np.max(np.abs(np.array(L0) - run.L0[k])) <= 1e-9


def _three_cable_platform():
    """scenarios/planar_rigid4.yaml without its lower-left cable: 3 cables for 3 DOF. At (2, 1.5)
    no tension distribution holds the platform level; with a free orientation it turns by -8 deg."""
    sc = load_scenario("scenarios/planar_rigid4.yaml")
    return replace(sc.robot, cables=sc.robot.cables[:3]), sc.inverse


def _three_cable_file(tmp_path) -> str:
    text = open("scenarios/planar_rigid4.yaml").read()
    lines = [ln for ln in text.splitlines() if "name: lower-left" not in ln]
    assert len(lines) == len(text.splitlines()) - 1
    s = tmp_path / "rigid3.yaml"
    s.write_text("\n".join(lines) + "\npaths:\n  l: {type: line, from: [1.8, 1.4], to: [2.2, 1.6], speed: 0.5, "
                 "acceleration: 1.0}\n")
    return s


def _count_ipopt(monkeypatch) -> list:
    calls = []
    orig = BodyInverse._run
    monkeypatch.setattr(BodyInverse, "_run", lambda self, *a, **k: calls.append(1) or orig(self, *a, **k))
    return calls


def test_a_free_orientation_path_is_compared_with_the_straight_models_own_answer(monkeypatch):
    """With a free orientation the straight-cable model chooses its own orientation too (it was
    held level, where this platform has no tension distribution: every sag_error_m was empty and
    each sample's straight IK failed after a multistart, 294 s for 371 samples). Each number is
    checked: the straight lengths hold the weightless robot at the target, in the orientation the
    straight model chose; the real robot, with the same lengths, lies sag_error_m away. The
    comparison needs no more IPOPT solves than the path itself."""
    from cdpm_nlp.paths import pose as body_path
    from cdpm_nlp.direct.pose import BodyDirect
    from cdpm_nlp.straight.cost import straight_robot

    robot, settings = _three_cable_platform()
    spec = PathSpec("l", "line", 0.5, 1.0, points=((1.8, 1.4), (2.2, 1.6)))
    samples = sample_path(spec, 10.0)
    calls, phase = _count_ipopt(monkeypatch), {}
    column = body_path.sag_column

    def timed(arr, costs_of, say=None):
        phase["before"] = len(calls)
        column(arr, costs_of, say)
        phase["sag"] = len(calls) - phase["before"]

    monkeypatch.setattr(body_path, "sag_column", timed)
    run = solve_body_path(robot, settings, samples, spec=spec, sag_cost=True, free_orientation=True, compiled=False)
    K = len(samples)
    assert run.counts["reached"] == K and np.ptp(run.angles) > 0
    assert np.all(np.isfinite(run.sag_error)) and run.summary()["sag_error_missing"] == []
    assert phase["sag"] <= max(phase["before"], 2), phase
    straight = straight_robot(robot)
    ik = BodyInverse(straight, replace(settings, lambda_max=float("inf"), objective="tension"))
    for k in (0, K // 2, K - 1):
        p = samples.position[k]
        ans = ik.solve(p, None, free_orientation=True)
        assert ans.reached
        L0 = np.array([c.L0 for c in ans.cables])
        back = BodyDirect(straight).solve(L0, start=(p, ans.angles), describe=False)
        assert back.solved and np.max(np.abs(back.position - p)) <= 1e-9
        assert abs(float(back.angles[0] - ans.angles[0])) <= 1e-9
        real = BodyDirect(robot).solve(L0, start=(p, ans.angles), describe=False)
        assert real.solved
        err = float(np.linalg.norm(real.position - p))
        assert 0 < err < 1e-2 and abs(err - run.sag_error[k]) <= 1e-9


def test_where_the_straight_model_has_no_answer_the_path_says_why(monkeypatch, tmp_path, capsys):
    """A reached sample without a sag_error_m is counted with its reason: in path.json's summary,
    the report and the command's summary (here the straight model is made to fail beyond x = 2)."""
    from cdpm_nlp.straight.cost import SagCost
    from cdpm_nlp.straight.solver import SagCostSolver

    orig = SagCostSolver.at
    why = "straight-cable IK unreachable: no tension distribution (test)"

    def at(self, target, angles=None, warm=None):
        if target[0] > 2.0:
            return SagCost(tuple(target), None, None, float("nan"), why, None, float("nan")), None
        return orig(self, target, angles, warm)

    monkeypatch.setattr(SagCostSolver, "at", at)
    s, out = _three_cable_file(tmp_path), tmp_path / "o"
    code, text, err = cli(["path", s, "l", "--free-orientation", "--out", out], capsys)
    assert code == 0, err
    rows = [ln.split(",") for ln in (out / "path.csv").read_text().splitlines()]
    col, x = rows[0].index("sag_error_m"), rows[0].index("x_m")
    beyond = [r for r in rows[1:] if float(r[x]) > 2.0]
    assert beyond and all(r[col] == "" for r in beyond)
    assert all(r[col] != "" for r in rows[1:] if float(r[x]) <= 2.0)
    gaps = json.loads((out / "path.json").read_text())["summary"]["sag_error_missing"]
    assert gaps == [{"reason": why, "samples": len(beyond), "first_sample": rows[1:].index(beyond[0]),
                     "first_t_s": float(beyond[0][0])}]
    assert f"sag_error_m empty at {len(beyond)} reached samples" in text and why in text
    assert why in (out / "report.md").read_text()


def test_ik_targets_with_a_free_orientation_fills_the_sag_column(tmp_path, capsys):
    s = _three_cable_file(tmp_path)
    f = tmp_path / "t.csv"
    f.write_text("x,y\n2.0,1.5\n1.8,1.4\n2.2,1.6\n")
    code, text, err = cli(["ik", s, "--targets", f, "--free-orientation"], capsys)
    assert code == 0, err
    rows = [ln.split(",") for ln in text.splitlines()]
    col = rows[0].index("sag_error_m")
    assert len(rows) == 1 + 3 and all(0 < float(r[col]) < 1e-2 for r in rows[1:])
    assert "sag_error_m empty" not in err


def test_poses_no_orientation_holds_are_proven_unreachable_without_a_solve(monkeypatch):
    """With a free orientation, beside the frame (every anchor on one side of any attachment) or
    above it (the cables' caps cannot lift the weight) the verdict is an exact 'unreachable' with
    no solve (it was 'failed' after two multistarts, seconds each); every DK equilibrium of random
    lengths, within the caps, escapes both arguments."""
    from cdpm_nlp.direct.pose import BodyDirect

    calls = _count_ipopt(monkeypatch)
    rng = np.random.default_rng(5)
    for robot, settings in (_three_cable_platform(), (load_scenario("scenarios/planar_rigid4.yaml").robot, None)):
        ik = BodyInverse(robot, settings)
        for p in ((-0.5, 1.5), (4.6, 0.5), (2.0, 3.6)):
            del calls[:]
            res = ik.solve(np.array(p), None, free_orientation=True)
            assert res.status.value == "unreachable" and res.method == "proof" and not calls, (p, res.reason)
        from cdpm_nlp.inverse.pose_proofs import any_orientation_proof

        dk, seen = BodyDirect(robot), 0
        for _ in range(40):
            p, a = rng.uniform([0.8, 0.6], [3.2, 2.4]), rng.uniform(-0.3, 0.3, 1)
            L0 = np.linalg.norm(robot.attachment_world(p, a) - robot.anchors, axis=1) * rng.uniform(0.995, 1.03, robot.n)
            eq = dk.solve(L0, start=(p, a))
            if not eq.solved or max(max(c.tension_end, c.tension_anchor) for c in eq.cables) > np.min(ik.data.tmax):
                continue
            seen += 1
            assert any_orientation_proof(robot, eq.position, ik.data.tmax) is None, (eq.position, eq.angles)
        assert seen >= 10
