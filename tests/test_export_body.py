"""C export of body robots (export.build with export.pose, `cdpm-nlp export` on spatial and
rigid-platform scenarios): the generated C, compiled with cc -O2, follows a path of poses and
agrees with the Python warm chain within 1e-9 m on L0; its parameters are those of BodyProblemData;
bad input is a one-line usage error."""
from __future__ import annotations

import math
import os
import shutil
import subprocess

import numpy as np
import pytest

from cdpm_nlp.export import build as export
from cdpm_nlp.export import pose
from cdpm_nlp.inverse.pose import BodyInverse
from cdpm_nlp.inverse.pose_nlp import BodyProblemData
from cdpm_nlp.model.scenario import load_scenario

from .conftest import HANG_GUARD_S, cli, one_line_error

CC = shutil.which(os.environ.get("CDPM_NLP_CC") or os.environ.get("CC") or "cc")
# the flags of a controller project that builds with -Werror: the export compiles without a warning
STRICT = ("-O2", "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler")

DRIVER = r"""
#include <stdio.h>
#include "@P@.h"
/* reads poses (@M@_NQ numbers each); per pose: status iterations L0[N] t_end[N] t_anchor[N] */
int main(void) {
  @P@_state s;
  double q[@M@_NQ], L0[@M@_N], te[@M@_N], ta[@M@_N];
  int i, st;
  @P@_init(&s);
  for (;;) {
    for (i = 0; i < @M@_NQ; ++i) if (scanf("%lf", &q[i]) != 1) return 0;
    st = @P@_step(q, &s, L0, te, ta);
    printf("%d %d", st, s.iterations);
    for (i = 0; i < @M@_N; ++i) printf(" %.17g", L0[i]);
    for (i = 0; i < @M@_N; ++i) printf(" %.17g", te[i]);
    for (i = 0; i < @M@_N; ++i) printf(" %.17g", ta[i]);
    printf(" %.17g\n", s.L0[0]);
  }
}
"""


def _compile(ex, folder):
    for name, text in ex.files.items():
        (folder / name).write_text(text)
    (folder / "driver.c").write_text(DRIVER.replace("@P@", ex.prefix).replace("@M@", ex.prefix.upper()))
    exe = folder / "driver"
    obj = folder / f"{ex.prefix}.o"  # the export itself compiles without a warning (controllers use -Werror)
    for cmd in ([*STRICT, "-c", str(folder / f"{ex.prefix}.c"), "-o", str(obj)],
                ["-O2", "-std=c99", "-Wall", str(obj), str(folder / "driver.c"), "-o", str(exe), "-lm"]):
        run = subprocess.run([CC, *cmd], capture_output=True, text=True, timeout=HANG_GUARD_S)
        assert run.returncode == 0, run.stderr[-2000:]
    return exe


def _run(exe, poses, n):
    text = "\n".join(" ".join(repr(float(v)) for v in q) for q in poses) + "\n"
    out = subprocess.run([str(exe)], input=text, capture_output=True, text=True, timeout=HANG_GUARD_S, check=True)
    rows = []
    for line in out.stdout.splitlines():
        f = line.split()
        v = np.array([float(x) for x in f[2:]])
        rows.append({"status": int(f[0]), "iterations": int(f[1]), "L0": v[:n], "t_end": v[n:2 * n],
                     "t_anchor": v[2 * n:3 * n], "state_L0_1": v[3 * n]})
    return rows


def _path(sc, start, k: int = 40, radius: float = 0.04, wobble_deg: float = 0.6):
    """Poses on a circle through the start (steps of about 6 mm), the first angle wobbling (rigid)."""
    r, d = sc.robot, sc.robot.dim
    out = []
    for th in np.linspace(0.0, 2 * math.pi, k)[1:]:
        q = np.array(start, dtype=float)
        q[0] += radius * (math.cos(th) - 1.0)
        q[1] += radius * math.sin(th)
        if r.rigid:
            q[d] += math.radians(wobble_deg) * math.sin(th)
        out.append(q)
    return out


CASES = [("cogiro8", "sum", None), ("crane4", "tension", None), ("planar_rigid4", "tension", (1.7, 1.3)),
         ("cogiro8", "max", None)]


@needs_cc
@pytest.mark.parametrize("name,objective,start", CASES)
def test_c_step_agrees_with_the_python_warm_chain(name, objective, start, tmp_path):
    """Every step certified (status 0), L0 within 1e-9 m of the Python warm chain's and the end
    tensions within 1e-9 relative, on a spatial rigid, a spatial point-mass and a planar rigid robot."""
    sc = load_scenario(f"scenarios/{name}.yaml")
    r = sc.robot
    ex = export.build_export(sc, objective=objective, start=start)
    exe = _compile(ex, tmp_path)
    poses = _path(sc, ex.start)
    rows = _run(exe, poses, r.n)
    ik = BodyInverse(r, sc.inverse)
    d = r.dim
    split = (lambda q: (q[:d], q[d:])) if r.rigid else (lambda q: (q[:d], None))
    prev = ik.solve(*split(np.array(ex.start)), objective=objective)
    assert len(rows) == len(poses)
    for q, row in zip(poses, rows):
        prev = ik.solve(*split(q), objective=objective, warm=prev)
        assert prev.reached and row["status"] == 0, (q, row["status"], prev.method)
        np.testing.assert_allclose(row["L0"], [c.L0 for c in prev.cables], rtol=0, atol=1e-9)
        np.testing.assert_allclose(row["t_end"], [c.tension_end for c in prev.cables], rtol=1e-9)
        np.testing.assert_allclose(row["t_anchor"], [c.tension_anchor for c in prev.cables], rtol=1e-9)
        assert row["state_L0_1"] == row["L0"][0]  # the state holds the new solution
    assert max(row["iterations"] for row in rows) <= export.DEFAULT_ITERATIONS


@needs_cc
def test_a_pose_that_is_not_finite_is_status_3_and_keeps_the_state(tmp_path):
    sc = load_scenario("scenarios/crane4.yaml")
    ex = export.build_export(sc, objective="tension")
    exe = _compile(ex, tmp_path)
    q = np.array(ex.start)
    bad = q.copy()
    bad[1] = math.nan
    step = q + np.array([0.002, 0.0, 0.0])
    rows = _run(exe, [bad, step], sc.robot.n)
    assert rows[0]["status"] == 3
    assert rows[1]["status"] == 0  # from the start state, untouched by the bad pose
    ref = BodyInverse(sc.robot, sc.inverse).solve(step, objective="tension")
    np.testing.assert_allclose(rows[1]["L0"], [c.L0 for c in ref.cables], atol=1e-9)


@pytest.mark.parametrize("name", ["cogiro8", "crane4", "planar_rigid4"])
def test_parameters_are_those_of_body_problem_data(name):
    """The generated prep function is BodyProblemData.data at random poses (1e-14), including the
    'end higher' flags of the tension objective and the horizontal basis baked at the start."""
    sc = load_scenario(f"scenarios/{name}.yaml")
    r = sc.robot
    rng = np.random.default_rng(2)
    t0 = np.array(sc.targets[0].position)
    a0 = np.zeros(r.n_angles)
    b = pose.bake(r, sc.inverse, "tension", 1.1, (), t0, a0)
    prep = pose.prep_function(b, "prep")
    pd = BodyProblemData(r, sc.inverse)
    for _ in range(5):
        t = t0 + rng.uniform(-0.3, 0.3, r.dim)
        a = rng.uniform(-0.1, 0.1, r.n_angles)
        prob = pd.data(t, a, 1.1, "tension", (), False, None)
        p, lbx, ubx, scales = (np.asarray(v).ravel() for v in prep(np.concatenate([t, a])))
        if r.dim == 3 and not r.rigid:  # the basis is the start's: the same span, other numbers
            k = prob["p"].size - b.basis.size
            np.testing.assert_allclose(p[:k], prob["p"][:k], rtol=1e-14, atol=1e-15)
        else:
            np.testing.assert_allclose(p, prob["p"], rtol=1e-14, atol=1e-15)
        np.testing.assert_array_equal(lbx, prob["lbx"])
        np.testing.assert_array_equal(ubx, prob["ubx"])
        np.testing.assert_allclose(scales, [prob["Lr"], prob["Fr"], *prob["l"]], rtol=1e-14)


def test_generated_c_needs_only_the_standard_library():
    sc = load_scenario("scenarios/cogiro8.yaml")
    ex = export.build_export(sc)
    c, h = ex.files[f"{ex.prefix}.c"], ex.files[f"{ex.prefix}.h"]
    assert set(export.includes(c)) <= set(export.ALLOWED_INCLUDES) | {f"{ex.prefix}.h"}
    assert export.includes(h) == []
    assert f"int {ex.prefix}_step(const double pose[{ex.prefix.upper()}_NQ], {ex.prefix}_state *state" in h


def test_export_command_on_a_spatial_scenario_and_its_bad_input(tmp_path, capsys):
    out = tmp_path / "c"
    code, stdout, _ = cli(["export", "scenarios/cogiro8.yaml", "--out", str(out), "--start", "0", "0", "2",
                           "--orientation", "0", "0", "5"], capsys)
    assert code == 0, stdout
    assert sorted(p.name for p in out.iterdir()) == sorted(export.files_of("cogiro8"))
    for args, field in [(["--start", "0", "0"], "--start"), (["--orientation", "0", "0"], "--orientation"),
                        (["--start", "0", "0", "9"], "--start")]:
        bad = tmp_path / f"bad{len(args)}{args[-1]}"
        code, _, err = cli(["export", "scenarios/cogiro8.yaml", "--out", str(bad), *args, "--quiet"], capsys)
        assert code == 2 and one_line_error(err) and field in err, err
        assert not bad.exists()
    code, _, err = cli(["export", "scenarios/crane4.yaml", "--out", str(tmp_path / "x"), "--orientation", "5",
                        "--quiet"], capsys)
    assert code == 2 and one_line_error(err) and "--orientation" in err
    code, _, err = cli(["export", "scenarios/csb.yaml", "--out", str(tmp_path / "y"), "--start", "1", "2", "3",
                        "--quiet"], capsys)
    assert code == 2 and one_line_error(err) and "--start" in err


def test_a_degenerate_start_is_refused_with_the_reason():
    """planar_rigid4's first target is its axis of symmetry: two mirror cables hit Lambda_max together
    (more active rows than free variables), which a Newton step on a fixed active set cannot follow."""
    sc = load_scenario("scenarios/planar_rigid4.yaml")
    with pytest.raises(export.UsageError, match="degenerate"):
        export.build_export(sc, objective="tension")
