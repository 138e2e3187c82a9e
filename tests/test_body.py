"""Spatial robots and rigid platforms: physics of the shared body model (DK, IK, verification)."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import quad

from cdpm_nlp.model.robot import Cable, Robot

from cdpm_nlp.model.rotations import rotation
from cdpm_nlp.statics.verify import position_tol
from cdpm_nlp.direct.pose import BodyDirect
from cdpm_nlp.inverse.pose import BodyInverse
from cdpm_nlp.statics.start import structure_matrix
from cdpm_nlp.direct.paper import DirectSolver
from cdpm_nlp.errors import ScenarioError
from cdpm_nlp.inverse.scan import InverseSolver
from cdpm_nlp.model.settings import InverseSettings
from cdpm_nlp.model.scenario import load_scenario

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
CRANE = [(0.0, 0.0, 25.0), (60.0, 0.0, 25.0), (60.0, 50.0, 25.0), (0.0, 50.0, 25.0)]


def crane(EA=1e6, m=0.1, M=30.0, tmax=None) -> Robot:
    return Robot(tuple(Cable(a, EA, m, max_tension=tmax) for a in CRANE), M)


def planar_rigid(EA=1e5, m=0.05, com=(0.0, 0.0)) -> Robot:
    spec = [((0, 3.0), (-0.2, 0.1)), ((4, 3.0), (0.2, 0.1)), ((0, 0.0), (-0.2, -0.1)), ((4, 0.0), (0.2, -0.1))]
    return Robot(tuple(Cable(a, EA, m, attachment=b) for a, b in spec), 10.0, center_of_mass=com)


def integrated_end(h, V, L0, w, EA) -> np.ndarray:
    """Cable end offset by quadrature of dr/dS = (h, w S - V)/T (1 + T/EA): independent of the closed form."""
    h = np.atleast_1d(np.asarray(h, dtype=float))

    def T(S):
        return math.sqrt(float(h @ h) + (w * S - V) ** 2)

    comps = [quad(lambda S, k=k: h[k] / T(S) * (1 + T(S) / EA), 0, L0, epsabs=1e-14, epsrel=1e-13, limit=200)[0]
             for k in range(h.size)]
    comps.append(quad(lambda S: (w * S - V) / T(S) * (1 + T(S) / EA), 0, L0, epsabs=1e-14, epsrel=1e-13,
                      limit=200)[0])
    return np.array(comps)


def test_reached_answers_put_the_integrated_cables_on_the_attachments():
    """Spatial point mass and spatial rigid: each cable integrated from its anchor ends on its attachment."""
    sc = load_scenario("scenarios/cogiro8.yaml")
    for robot, target, ang in ((crane(), [20.0, 30.0, 12.0], None), (sc.robot, [1.0, -1.0, 2.0], np.radians([3, -2, 10]))):
        res = BodyInverse(robot).solve(target, ang)
        assert res.reached
        for i, c in enumerate(res.cables):
            end = robot.anchors[i] + integrated_end(c.h, c.V, c.L0, robot.weight_per_length[i], robot.EA[i])
            assert np.linalg.norm(end - np.array(c.attachment_world)) < 1e-8


@pytest.mark.parametrize("kind", ["spatial-point", "planar-rigid", "spatial-rigid"])
def test_massless_stiff_cables_reproduce_straight_cable_statics(kind):
    """n = DOF, weightless and very stiff cables: the tensions are the unique straight-cable ones."""
    if kind == "spatial-point":
        cables = [Cable(a, 1e12, 0.0) for a in [(0, 0, 5.0), (4, 0, 5.0), (1, 4, 5.0)]]
        robot, target, ang = Robot(tuple(cables), 5.0), np.array([1.5, 1.2, 1.0]), None
    elif kind == "planar-rigid":
        spec = [((0, 3.0), (-0.2, 0.1)), ((4, 3.0), (0.2, 0.1)), ((1, 4.0), (0.2, 0.1))]
        robot = Robot(tuple(Cable(a, 1e12, 0.0, attachment=b) for a, b in spec), 8.0, center_of_mass=(0.0, 0.02))
        target, ang = np.array([2.0, 1.4]), np.radians([4.0])
    else:
        # a suspended hexapod: anchors on a hexagon, attachment pairs on a triangle of the platform
        anchors = [(5 * math.cos(math.radians(60 * k)), 5 * math.sin(math.radians(60 * k)), 6.0) for k in range(6)]
        deg = [120 * (k // 2) + (60 if k % 2 else -60) + 30 for k in range(6)]
        att = [(0.5 * math.cos(math.radians(d)), 0.5 * math.sin(math.radians(d)), 0.0) for d in deg]
        robot = Robot(tuple(Cable(a, 1e12, 0.0, attachment=b) for a, b in zip(anchors, att)), 20.0, center_of_mass=(0, 0, -0.3))
        target, ang = np.array([0.3, -0.2, 2.0]), np.radians([2.0, -3.0, 5.0])
    A = structure_matrix(robot, target, ang if ang is not None else np.zeros(robot.n_angles))
    wrench = np.zeros(A.shape[0])
    wrench[robot.dim - 1] = robot.weight
    t = np.linalg.solve(A, wrench)
    assert np.all(t > 0), "a test robot must hold its platform with straight cables"
    res = BodyInverse(robot, InverseSettings(min_tension_ratio=0.0)).solve(target, ang)
    assert res.reached
    got = np.array([c.tension_end for c in res.cables])
    np.testing.assert_allclose(got, t, rtol=1e-6)


def _spatial(robot) -> Robot:
    """A planar point-mass robot placed in the plane y = 0 of a spatial frame."""
    cables = tuple(Cable((c.anchor[0], 0.0, c.anchor[1]), c.EA, c.mass_per_length, c.max_tension,
                             c.min_tension) for c in robot.cables)
    return Robot(cables, robot.mass, robot.gravity)


def test_csa_in_a_vertical_plane_of_space_gives_the_planar_answers():
    sc = load_scenario("scenarios/csa.yaml")
    sp = _spatial(sc.robot)
    L0 = np.array([1.05, 1.23, 1.99])
    d2, d3 = DirectSolver(sc.robot).solve(L0), BodyDirect(sp).solve(L0)
    assert d2.solved and d3.solved
    np.testing.assert_allclose(d3.position, [d2.position[0], 0.0, d2.position[1]], atol=1e-9)
    for a, b in zip(d2.cables, d3.cables):
        assert abs(a.tension_end - b.tension_end) <= 1e-9 * sc.robot.weight
    for target in [(0.3, -1.0), (1.1, -0.8)]:
        i2 = InverseSolver(sc.robot, sc.inverse).solve(target)
        i3 = BodyInverse(sp, sc.inverse).solve([target[0], 0.0, target[1]])
        assert i2.reached and i3.reached
        np.testing.assert_allclose([c.L0 for c in i3.cables], [c.L0 for c in i2.cables], atol=1e-9)
        np.testing.assert_allclose([c.H for c in i3.cables], np.abs([c.H for c in i2.cables]),
                                   atol=1e-9 * sc.robot.weight)


def test_rotating_the_robot_about_the_vertical_rotates_its_answers():
    sc = load_scenario("scenarios/cogiro8.yaml")
    r = sc.robot
    phi = math.radians(37.0)
    Rz = rotation([0.0, 0.0, phi], 3)
    cables = tuple(Cable(tuple(Rz @ np.array(c.anchor)), c.EA, c.mass_per_length,
                             c.max_tension, c.min_tension, c.attachment) for c in r.cables)
    rot = Robot(cables, r.mass, r.gravity, center_of_mass=r.center_of_mass)
    target, ang = np.array([0.8, -0.5, 2.2]), np.radians([2.0, 1.0, 5.0])
    # the rotated robot's pose: position Rz p, rotation Rz R (yaw + phi with the same roll, pitch)
    a = BodyInverse(r, sc.inverse).solve(target, ang)
    b = BodyInverse(rot, sc.inverse).solve(Rz @ target, ang + [0, 0, phi])
    assert a.reached and b.reached
    np.testing.assert_allclose([c.L0 for c in b.cables], [c.L0 for c in a.cables], rtol=1e-9)
    fa = np.array([c.force_on_platform for c in a.cables]) @ Rz.T
    np.testing.assert_allclose(np.array([c.force_on_platform for c in b.cables]), fa, atol=1e-7 * r.weight)


def test_coincident_attachments_are_a_point_mass():
    b = (0.1, -0.2, 0.05)
    cables = tuple(Cable(a, 1e6, 0.1, attachment=b) for a in CRANE)
    robot = Robot(cables, 30.0)
    assert robot.platform == "point" and robot.dof == 3 and robot.n_angles == 0
    with pytest.raises(ScenarioError, match="center_of_mass"):
        Robot(cables, 30.0, center_of_mass=(0.0, 0.0, 0.0))
    p = np.array([20.0, 30.0, 12.0])
    res = BodyInverse(robot).solve(p)
    ref = BodyInverse(crane()).solve(p + b)
    np.testing.assert_allclose([c.L0 for c in res.cables], [c.L0 for c in ref.cables], rtol=1e-10)


def test_mirror_symmetry_of_a_planar_rigid_platform():
    r = planar_rigid(com=(0.05, -0.02))
    m = r.mirrored()
    a = BodyInverse(r).solve([1.6, 1.4], np.radians([4.0]), objective="tension")
    b = BodyInverse(m).solve([-1.6, 1.4], np.radians([-4.0]), objective="tension")
    assert a.reached and b.reached
    np.testing.assert_allclose([c.L0 for c in b.cables], [c.L0 for c in a.cables], rtol=1e-8)


def test_inverted_platform_is_an_unstable_equilibrium():
    """Two cables from the top corners; centre of mass above the attachments: balanced by symmetry, unstable."""
    def robot(cz):
        spec = [((0.0, 3.0), (-0.2, 0.0)), ((4.0, 3.0), (0.2, 0.0))]
        return Robot(tuple(Cable(a, 1e5, 0.05, attachment=b) for a, b in spec), 10.0, center_of_mass=(0.0, cz))

    L0 = np.array([2.5, 2.5])
    for cz, stable in ((0.5, False), (-0.5, True)):
        res = BodyDirect(robot(cz)).solve(L0, start=(np.array([2.0, 1.0]), np.array([0.0])))
        assert res.solved
        assert abs(res.angles[0]) < 1e-9 and abs(res.position[0] - 2.0) < 1e-9
        assert res.stable is stable
        assert (np.min(res.stiffness_eigenvalues) < 0) is not stable


def test_ik_then_dk_returns_the_pose():
    sc = load_scenario("scenarios/cogiro8.yaml")
    for target, ang in (([0.5, 0.5, 2.0], np.radians([0, 0, 0])), ([-2.0, 1.0, 1.5], np.radians([4, -3, 15]))):
        res = BodyInverse(sc.robot, sc.inverse).solve(target, ang)
        assert res.reached
        dk = BodyDirect(sc.robot).solve([c.L0 for c in res.cables], start=(np.array(target), ang))
        assert dk.solved and dk.stable
        np.testing.assert_allclose(dk.position, target, atol=1e-8)
        np.testing.assert_allclose(rotation(dk.angles, 3), rotation(ang, 3), atol=1e-8)


def test_max_is_never_worse_than_sum_and_free_orientation_is_reported():
    r = planar_rigid()
    ik = BodyInverse(r)
    s, m = ik.solve([2.3, 1.2], np.radians([2.0])), ik.solve([2.3, 1.2], np.radians([2.0]), objective="max")
    assert s.reached and m.reached
    assert m.aspect_ratios.max() <= s.aspect_ratios.max() * (1 + 1e-9)
    free = ik.solve([2.3, 1.2], objective="tension", free_orientation=True, orientation_bound=math.radians(10))
    fixed = ik.solve([2.3, 1.2], np.radians([2.0]), objective="tension")
    assert free.reached and abs(free.angles[0]) <= math.radians(10) * (1 + 1e-9)
    assert free.to_dict()["orientation"] is not None
    ft = sum((c.tension_end if c.attachment_world[1] > r.anchors[i][1] else c.tension_anchor) ** 2
             for i, c in enumerate(free.cables))
    xt = sum((c.tension_end if c.attachment_world[1] > r.anchors[i][1] else c.tension_anchor) ** 2
             for i, c in enumerate(fixed.cables))
    assert ft <= xt * (1 + 1e-9)  # choosing the orientation can only lower the objective


def test_an_impossible_pose_is_unreachable_with_its_required_lambda():
    r = crane(EA=1e12, tmax=2000.0)  # capped: the sag cannot shrink below that of 2 kN
    res = BodyInverse(r, InverseSettings(lambda_max=1.00001)).solve([30.0, 25.0, 20.0])
    assert res.status.value == "unreachable"
    assert res.required_lambda > 1.00001
    ok = BodyInverse(r, InverseSettings(lambda_max=res.required_lambda * 1.001)).solve([30.0, 25.0, 20.0])
    assert ok.reached and ok.aspect_ratios.max() <= res.required_lambda * 1.001


@pytest.mark.parametrize("target", [[30.0, 25.0, 26.0], [70.0, 25.0, 10.0], [30.0, -3.0, 10.0]])
def test_cone_of_chords_proves_targets_above_or_outside_unreachable(target):
    res = BodyInverse(crane()).solve(target)
    assert res.status.value == "unreachable" and res.required_lambda is None
    assert "cone of chords" in res.proof


def test_cone_of_chords_claims_nothing_where_a_solution_exists():
    rng = np.random.default_rng(5)
    from cdpm_nlp.inverse.pose_proofs import cone_of_chords

    r = crane()
    for _ in range(200):
        p = rng.uniform([1, 1, 0], [59, 49, 24.5])
        assert cone_of_chords(r, p) is None
    # a planar robot in space with a target in its plane, and two cables (the target in their plane)
    two = Robot((Cable((0, 0, 5.0), 1e6, 0.1), Cable((4, 0, 5.0), 1e6, 0.1)), 2.0)
    assert cone_of_chords(two, [1.0, 0.0, 3.0]) is None
    res = BodyInverse(two).solve([1.0, 0.0, 3.0])
    assert res.reached
    off = BodyInverse(two).solve([1.0, 0.5, 3.0])
    assert off.status.value == "unreachable" and "cone of chords" in off.proof


def test_sweep_never_calls_unreachable_what_a_one_off_solve_reaches():
    """Continuation can carry the min-max solve into a far local optimum (CoGiRo low at the edge:
    Lambda* 28.7 continued, where the target is reached with Lambda < 1): the sweep re-solves afresh."""
    from cdpm_nlp.model.scenario_types import WorkspaceGrid
    from cdpm_nlp.workspace.pose_sweep import sweep

    sc = load_scenario("scenarios/cogiro8.yaml")
    grid = WorkspaceGrid(((0.0, 0.0, 1), (-4.0, 4.0, 5), (0.5, 0.5, 1)), (0.0, 0.0, 0.0))
    ws = sweep(sc, grid, jobs=1)
    solver = BodyInverse(sc.robot, sc.inverse)
    ys = grid.values()[1]
    for iy, y in enumerate(ys):
        one = solver.solve([0.0, y, 0.5])
        if ws.status[0, iy, 0] == "unreachable":
            assert not one.reached, y
        if one.reached:
            assert ws.status[0, iy, 0] == "reached"
            assert ws.required_lambda[0, iy, 0] <= one.aspect_ratios.max() * (1 + 1e-9)


def test_capped_cone_certificate_proves_a_too_weak_crane_unreachable():
    """2 kN caps cannot hold 30 kg 0.1 m under the anchors' plane (the pulls are nearly horizontal)."""
    r = crane(EA=1e12, tmax=2000.0)
    res = BodyInverse(r, InverseSettings(lambda_max=math.inf)).solve([30.0, 25.0, 24.9])
    assert res.status.value == "unreachable" and res.required_lambda is None
    assert "certificate" in res.proof
    ok = BodyInverse(crane(EA=1e12, tmax=2e5), InverseSettings(lambda_max=math.inf)).solve([30.0, 25.0, 24.9])
    assert ok.reached  # with strong enough cables it is reachable: the proof is about the caps


def test_capped_cone_certificate_never_excludes_an_equilibrium():
    """At DK equilibria, with caps just above the DK's own largest tensions and floors just below its
    end tensions, the proof never fires."""
    from cdpm_nlp.inverse.pose_certificate import capped_cone_proof

    rng = np.random.default_rng(11)
    sc = load_scenario("scenarios/cogiro8.yaml")
    robots = [(crane(), 3), (planar_rigid(), 2), (sc.robot, 3)]
    checked = 0
    for robot, dim in robots:
        for _ in range(6):
            if dim == 3 and robot.rigid:
                p, ang = rng.uniform([-3, -2, 1.0], [3, 2, 3.0]), np.radians(rng.uniform(-5, 5, 3))
            elif dim == 3:
                p, ang = rng.uniform([5, 5, 2.0], [55, 45, 22.0]), None
            else:
                p, ang = rng.uniform([1.0, 0.8], [3.0, 2.2]), np.radians(rng.uniform(-3, 3, 1))
            a = np.zeros(robot.n_angles) if ang is None else ang
            L0 = rng.uniform(0.999, 1.02) * np.linalg.norm(robot.attachment_world(p, a) - robot.anchors, axis=1)
            dk = BodyDirect(robot).solve(L0, start=(p, a))
            if not dk.solved:
                continue
            caps = np.array([max(c.tension_end, c.tension_anchor) for c in dk.cables]) * (1 + 1e-6)
            floors = np.array([c.tension_end for c in dk.cables]) * (1 - 1e-6)
            assert capped_cone_proof(robot, dk.position, dk.angles, caps) is None
            assert capped_cone_proof(robot, dk.position, dk.angles, caps, floors) is None
            checked += 1
    assert checked >= 12


def test_minimum_tension_cut_of_the_certificate_is_needed_and_sound():
    """Two capped cables from above and one from below with a large floor: the lower cable must pull
    down by at least floor/sqrt(2), more than the capped upper ones can carry with the weight."""
    from cdpm_nlp.inverse.pose_certificate import capped_cone_proof

    three = Robot((Cable((0.0, 2.0), 1e9, 1e-4), Cable((4.0, 2.0), 1e9, 1e-4),
                       Cable((3.0, -2.0), 1e9, 1e-4)), 1.0)
    p, W = np.array([1.0, 0.0]), three.weight
    caps = np.array([2 * W, 2 * W, 100 * W])
    assert capped_cone_proof(three, p, None, caps) is None
    assert capped_cone_proof(three, p, None, caps, np.array([0.0, 0.0, 3 * W])) is not None
    res = BodyInverse(three, InverseSettings(lambda_max=math.inf, min_tension_ratio=0.0)).solve(p, objective="tension")
    assert res.reached  # without the floor the pose is held
    te = np.array([c.tension_end for c in res.cables])
    assert np.all(np.maximum(te, [c.tension_anchor for c in res.cables]) <= caps)  # a witness within the caps
    assert capped_cone_proof(three, p, None, caps, te * (1 - 1e-6)) is None


@pytest.mark.parametrize("name", ["csa", "csb"])
def test_planar_robot_in_space_matches_the_planar_global_answers(name):
    """The spatial multistart against the planar solver's global scan, on the paper's robots placed
    in y = 0: the same verdicts and objective values (measured on 240 random targets: 0 worse)."""
    sc = load_scenario(f"scenarios/{name}.yaml")
    sp = _spatial(sc.robot)
    rng = np.random.default_rng(4)
    planar, body = InverseSolver(sc.robot, sc.inverse), BodyInverse(sp, sc.inverse)
    for _ in range(6):
        t = (rng.uniform(0.05, 1.95), rng.uniform(-2.0, -0.3))
        for obj in ("sum", "max"):
            a, b = planar.solve(t, objective=obj), body.solve([t[0], 0.0, t[1]], objective=obj)
            assert a.status == b.status, (t, obj)
            if a.reached:
                fa, fb = ((x.aspect_ratios.sum() if obj == "sum" else x.aspect_ratios.max()) for x in (a, b))
                assert fb <= fa * (1 + 1e-7), (t, obj)


@pytest.mark.parametrize("kind", ["crane", "planar-rigid", "cogiro"])
@pytest.mark.parametrize("objective", ["sum", "max"])
def test_warm_newton_path_gives_the_cold_answer(kind, objective):
    """A solve warm-started from a neighbour's answer takes the active-set Newton fast path, and
    lands on the answer a cold multistart finds there (the same local optimum, verified): along a
    line of poses 1 mm apart, and after a 5 cm jump. (Poses off the symmetric centre: where every
    Lambda ties by symmetry the active set is degenerate, Newton declines and IPOPT takes over.)"""
    if kind == "crane":
        robot, p0, ang, step = crane(), np.array([21.0, 17.0, 12.0]), None, np.array([1e-3, -5e-4, 2e-4])
    elif kind == "planar-rigid":
        robot, p0, ang, step = planar_rigid(), np.array([1.6, 1.2]), np.radians([3.0]), np.array([1e-3, 5e-4])
    else:
        robot = load_scenario(ROOT / "scenarios" / "cogiro8.yaml").robot
        p0, ang, step = np.array([0.5, 0.3, 2.0]), np.radians([0.0, 0.0, 5.0]), np.array([1e-3, -1e-3, 5e-4])
    ik = BodyInverse(robot)
    res = ik.solve(p0, ang, objective=objective)
    assert res.reached
    methods = []
    for k in (1, 2, 3, 50):
        p = p0 + k * step
        warm = ik.solve(p, ang, objective=objective, warm=res)
        cold = BodyInverse(robot).solve(p, ang, objective=objective)
        assert warm.reached and cold.reached
        methods.append(warm.method)
        assert np.allclose([c.L0 for c in warm.cables], [c.L0 for c in cold.cables], rtol=0, atol=1e-9)
        assert np.allclose(warm.aspect_ratios, cold.aspect_ratios, rtol=1e-10, atol=0)
        assert warm.verification.ok(position_tol(robot))
        res = warm
    assert methods[:3] == ["newton"] * 3


def test_sag_cost_is_zero_for_weightless_cables_and_the_straight_lengths_are_the_min_norm_ones():
    """Straight-cable lengths (straight.solver): with weightless cables the straight model is the
    robot, so its lengths put the platform on the target; with heavy cables they are
    l_i / (1 + T_i/EA_i) with the least-norm tensions T = pinv(A) w (bounds inactive), and the
    platform really settles where the DK of those lengths says, away from the target."""
    from cdpm_nlp.straight.solver import SagCostSolver

    light = Robot(tuple(Cable(a, 1e6, 0.0) for a in CRANE), 30.0)
    target = np.array([21.0, 17.0, 12.0])
    c, _ = SagCostSolver(light).at(target)
    assert c.error < 1e-9 and not c.reason
    rigid = Robot(tuple(replace(cb, mass_per_length=0.0) for cb in planar_rigid().cables), 10.0)
    c, _ = SagCostSolver(rigid).at(np.array([1.6, 1.2]), np.radians([3.0]))
    assert c.error < 1e-9 and c.rotation_error_deg < 1e-7
    heavy = crane(EA=2e5, m=0.5)
    c, _ = SagCostSolver(heavy).at(target)
    A = structure_matrix(heavy, target, np.zeros(0))
    w = np.zeros(A.shape[0])
    w[-1] = heavy.weight
    T = np.linalg.pinv(A) @ w
    l = np.linalg.norm(heavy.anchors - target, axis=1)
    np.testing.assert_allclose(c.lengths, l / (1 + T / heavy.EA), rtol=1e-9)
    dk = BodyDirect(heavy).solve(c.lengths, start=(target, np.zeros(0)))
    assert dk.solved
    np.testing.assert_allclose(dk.position, c.position, atol=1e-9)
    assert abs(c.error - np.linalg.norm(dk.position - target)) < 1e-12
    assert c.error > 1e-3  # half-kilogram-per-metre cables over 30 m sag by centimetres
    # with the same lengths, sagging cables span shorter chords: they hold the platform higher
    assert dk.position[2] > target[2]


@pytest.mark.parametrize("objective", ["sum", "max", "tension"])
def test_cold_newton_starts_find_the_multistart_answers_of_ipopt(objective, monkeypatch):
    """The multistart's starts first try Newton's method on a guessed active set (certified like
    the warm path): on CoGiRo and the crane, the answers equal those of IPOPT alone."""
    sc = load_scenario(ROOT / "scenarios" / "cogiro8.yaml")
    rng = np.random.default_rng(3)
    cases = [(sc.robot, np.array([rng.uniform(-4, 4), rng.uniform(-3, 3), rng.uniform(1, 3)])) for _ in range(4)]
    cases += [(crane(), np.array([rng.uniform(10, 50), rng.uniform(10, 40), rng.uniform(5, 20)])) for _ in range(4)]
    with_newton = [BodyInverse(r).solve(p, objective=objective) for r, p in cases]
    monkeypatch.setattr(BodyInverse, "_cold", lambda self, *a, **k: None)
    ipopt = [BodyInverse(r).solve(p, objective=objective) for r, p in cases]
    for a, b in zip(with_newton, ipopt):
        assert a.reached and b.reached
        np.testing.assert_allclose([c.L0 for c in a.cables], [c.L0 for c in b.cables], rtol=0, atol=1e-8)
    if objective != "max":
        assert sum(r.method == "newton" for r in with_newton) >= 6


def test_a_rigid_platform_with_two_equilibria_for_the_same_lengths():
    """CoGiRo at lengths 1.01 times the chords to (-1.5, -4, 1.5): from that start pose Newton's
    method (the default) finds a stable equilibrium 0.22 m below it; IPOPT (newton=False) started
    0.8-1 m above finds an unstable, tumbled one about 0.8 m above (from the pose itself it may too,
    or stop at its iteration limit: that depends on the machine's floating point, so the starts
    above are tried in turn); both verify (cable ends on the attachments, balance), with the same
    lengths: the start matters, and the stability flag tells them apart."""
    r = load_scenario(ROOT / "scenarios" / "cogiro8.yaml").robot
    p = np.array([-1.5, -4.0, 1.5])
    l = np.linalg.norm(r.attachment_world(p, np.zeros(3)) - r.anchors, axis=1)
    a = BodyDirect(r).solve(1.01 * l, start=(p, np.zeros(3)))
    for dz in (0.0, 0.8, 1.0):
        b = BodyDirect(r).solve(1.01 * l, start=(p + [0.0, 0.0, dz], np.zeros(3)), newton=False)
        if b.solved and not b.stable:
            break
    assert a.solved and b.solved and a.method == "newton" and b.method == "ipopt"
    assert a.stable and not b.stable
    assert np.linalg.norm(a.position - b.position) > 0.5
    for d in (a, b):
        assert d.verification.ok(position_tol(r))
