"""C export of a planar point mass (export.build with export.scan, `cdpm-nlp export`): the generated
C, compiled with cc -O2, follows a path with the Python warm chain's answers (L0 within 1e-9 m),
says when the active set changes or the target leaves the exported domain, and needs only the C
standard library and libm. The parts mirrored from the Python solver (parameters and bounds per
target, the KKT pieces) are compared directly, without a compiler."""
import math
import os
import shutil
import subprocess
import textwrap

import numpy as np
import pytest

from cdpm_nlp import Cable, InverseSettings, InverseSolver, Robot
from cdpm_nlp.export import build as export
from cdpm_nlp.export import scan
from cdpm_nlp.export.source import state_fields
from cdpm_nlp.cli.main import main
from cdpm_nlp.inverse.scan_nlp import ProblemData
from cdpm_nlp.model.scenario_types import Scenario

from .conftest import HANG_GUARD_S, SCENARIOS

CSB = str(SCENARIOS / "csb.yaml")
CC = shutil.which(os.environ.get("CDPM_NLP_CC") or os.environ.get("CC") or "cc")
# the flags of a controller project that builds with -Werror: the export compiles without a warning
STRICT = ("-O2", "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler")

DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "@P@.h"
/* reads "x y" lines ("init": back to the start state; "load" and the state's fields in
 * export.source.state_fields order: that state); per target line: status iterations L0[N] t_end[N]
 * t_anchor[N] state.target state.L0[N] */
static void rd(double *v, int n) { int i; for (i = 0; i < n; ++i) if (scanf("%lf", &v[i]) != 1) exit(3); }
static void rdc(signed char *v, int n) { int i; double d; for (i = 0; i < n; ++i) { rd(&d, 1); v[i] = (signed char)d; } }
int main(void) {
  @P@_state s;
  double t[2], L0[@M@_N], te[@M@_N], ta[@M@_N], d;
  char a[64], b[64];
  int i, st;
  @P@_init(&s);
  while (scanf("%63s", a) == 1) {
    if (strcmp(a, "init") == 0) { @P@_init(&s); continue; }
    if (strcmp(a, "load") == 0) {
      rd(s.target, 2); rd(s.H, @M@_N); rd(s.V, @M@_N); rd(s.L0, @M@_N); rd(s.lam_g, @M@_NG);
      rdc(s.x_at, @M@_NX); rdc(s.g_at, @M@_NG); rd(&d, 1); s.has_prev = (int)d;
      rd(s.prev_target, 2); rd(s.prev_H, @M@_N); rd(s.prev_V, @M@_N); rd(s.prev_L0, @M@_N);
      rd(s.prev_lam_g, @M@_NG);
      continue;
    }
    if (scanf("%63s", b) != 1) return 1;
    t[0] = strtod(a, NULL);
    t[1] = strtod(b, NULL);
    st = @P@_step(t, &s, L0, te, ta);
    printf("%d %d", st, s.iterations);
    for (i = 0; i < @M@_N; ++i) printf(" %.17g", L0[i]);
    for (i = 0; i < @M@_N; ++i) printf(" %.17g", te[i]);
    for (i = 0; i < @M@_N; ++i) printf(" %.17g", ta[i]);
    printf(" %.17g %.17g", s.target[0], s.target[1]);
    for (i = 0; i < @M@_N; ++i) printf(" %.17g", s.L0[i]);
    printf("\n");
  }
  return 0;
}
"""


class Compiled:
    """An export compiled with a driver that steps along the targets given on stdin."""

    def __init__(self, ex: export.Export, folder):
        self.ex, self.n, self.folder = ex, ex.baked.n, folder
        for name, text in ex.files.items():
            (folder / name).write_text(text)
        self.obj = folder / f"{ex.prefix}.o"
        self._cc(*STRICT, "-c", str(folder / f"{ex.prefix}.c"), "-o", str(self.obj))
        self.exe = self.link("driver", DRIVER.replace("@P@", ex.prefix).replace("@M@", ex.prefix.upper()))

    def _cc(self, *args):
        run = subprocess.run([CC, "-O2", "-std=c99", "-Wall", *args], capture_output=True, text=True, timeout=HANG_GUARD_S)
        assert run.returncode == 0, run.stderr[-2000:]
        return run

    def link(self, name: str, source: str):
        """An executable of a C program ``source`` linked with the export."""
        (self.folder / f"{name}.c").write_text(source)
        self._cc(str(self.folder / f"{name}.c"), str(self.obj), "-o", str(self.folder / name), "-lm")
        return self.folder / name

    def run(self, targets):
        """One row per target; a target None re-initialises the state, a dict (``export.state_of``)
        loads that state (no row)."""
        def line(t):
            if t is None:
                return "init"
            if isinstance(t, dict):
                return "load " + " ".join(repr(float(v)) for k in state_fields(scan) for v in np.ravel(t[k]))
            return f"{float(t[0])!r} {float(t[1])!r}"

        text = "\n".join(line(t) for t in targets) + "\n"
        out = subprocess.run([str(self.exe)], input=text, capture_output=True, text=True, timeout=HANG_GUARD_S, check=True)
        rows = []
        n = self.n
        for line in out.stdout.splitlines():
            f = line.split()
            v = np.array([float(x) for x in f[2:]])
            rows.append({"status": int(f[0]), "iterations": int(f[1]), "L0": v[:n], "t_end": v[n:2 * n],
                         "t_anchor": v[2 * n:3 * n], "state_target": v[3 * n:3 * n + 2], "state_L0": v[3 * n + 2:]})
        assert len(rows) == sum(t is not None and not isinstance(t, dict) for t in targets)
        return rows


def _arc(centre, radius, a0, a1, k):
    th = np.linspace(a0, a1, k)
    return np.column_stack([centre[0] + radius * np.cos(th), centre[1] + radius * np.sin(th)])


def _chain(sc, points, objective, lambda_max=None):
    """The Python warm chain along the points (the first is the export's start)."""
    ik = InverseSolver(sc.robot, sc.inverse)
    prev = ik.solve(tuple(points[0]), objective=objective, lambda_max=lambda_max, required=False)
    out = []
    for t in points[1:]:
        prev = ik.solve(tuple(t), objective=objective, lambda_max=lambda_max, warm=prev.warm, required=False)
        out.append(prev)
    return out


def _frame():
    """Four anchors at a square's corners: targets inside their hull take the default tension cap."""
    cab = tuple(Cable(a, 1e4, 0.05) for a in ((0.0, 0.0), (2.0, 0.0), (0.0, -2.0), (2.0, -2.0)))
    return Scenario("frame 4", Robot(cab, mass=1.0), InverseSettings(max_strain=0.005))


PATH = _arc((0.9, -1.2), 0.1, math.pi, 1.5 * math.pi, 201)  # between anchors 2 and 3, ~0.8 mm steps


@pytest.fixture(scope="module")
def csb_sum(csb, tmp_path_factory):
    if CC is None:
        pytest.skip("no C compiler")
    return Compiled(export.build_export(csb, objective="sum", start=PATH[0]), tmp_path_factory.mktemp("csb_sum"))


# --------------------------------------------------------------------------- without a compiler
@pytest.mark.parametrize("objective", ["sum", "max", "tension"])
def test_parameters_and_bounds_are_those_of_problem_data(csb, objective):
    sc = csb
    b = scan.bake(sc.robot, sc.inverse, objective, 1.1, ((2, 1.0079),), (0.8, -1.2))
    prep = scan.prep_function(b, "prep")
    pd = ProblemData(sc.robot, sc.inverse)
    for t in [(0.8, -1.2), (0.6, -0.3), (1.2, -2.1), (0.9, -1.0)]:
        prob = pd.data(np.array(t), 1.1, objective, ((2, 1.0079),))
        p, lbx, ubx, scales = (np.asarray(v).ravel() for v in prep(t))
        np.testing.assert_allclose(p, prob["p"], rtol=1e-15, atol=0)
        np.testing.assert_array_equal(np.isinf(lbx), np.isinf(prob["lbx"]))
        np.testing.assert_allclose(lbx, prob["lbx"], rtol=1e-15, atol=0)
        np.testing.assert_allclose(ubx, prob["ubx"], rtol=1e-15, atol=0)
        np.testing.assert_array_equal(b.lbg, prob["lbg"])
        np.testing.assert_array_equal(b.ubg, prob["ubg"])
        np.testing.assert_allclose(scales, [prob["Lr"], prob["Fr"], *prob["l"]], rtol=1e-15)


def test_parameters_with_default_caps_inside_the_hull():
    sc = _frame()
    b = scan.bake(sc.robot, sc.inverse, "sum", 1.1, (), (0.8, -1.1))
    assert b.hull and b.check_hull and np.all(np.isfinite(b.tmax))
    prob = ProblemData(sc.robot, sc.inverse).data(np.array([0.9, -1.2]), 1.1, "sum", ())
    p, lbx, ubx, _ = (np.asarray(v).ravel() for v in scan.prep_function(b, "prep")((0.9, -1.2)))
    np.testing.assert_allclose(p, prob["p"], rtol=1e-15, atol=0)
    np.testing.assert_allclose(lbx, prob["lbx"], rtol=1e-15, atol=0)
    np.testing.assert_allclose(ubx, prob["ubx"], rtol=1e-15, atol=0)
    np.testing.assert_array_equal(b.ubg, prob["ubg"])


@pytest.mark.parametrize("objective", ["sum", "max", "tension"])
def test_kkt_pieces_are_those_of_the_newton_method(csb, objective):
    """The exported function (rows that can be active, common subexpressions merged) gives the
    gradient, constraints, Jacobian and Hessian of the Python Newton method's KKT function."""
    ik = InverseSolver(csb.robot, csb.inverse)
    b = scan.bake(csb.robot, csb.inverse, objective, 1.1, (), (0.8, -1.2))
    ev = scan.eval_function(b, "ev")
    prob = ik.local.problem.data(np.array([0.8, -1.2]), 1.1, objective, ())
    rng = np.random.default_rng(3)
    rows = b.rows
    for _ in range(5):
        x = prob["lbx"].copy()
        x[~np.isfinite(x)] = 0.0
        x = np.abs(x) + rng.uniform(0.2, 1.0, x.size)
        lam = np.zeros(b.ng)
        lam[rows] = rng.normal(size=rows.size)
        gf, g, J, HL = ik.local._kkt[objective](x, prob["p"], lam)
        egf, eg, eJ, eHL = (np.asarray(v) for v in ev(x, lam[rows], prob["p"]))
        np.testing.assert_allclose(egf.ravel(), gf, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(eg.ravel(), g[rows], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(eJ, J[rows], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(eHL, HL, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("objective", ["sum", "max"])
def test_kkt_matrix_is_block_arrowhead_in_the_exported_order(csb, objective):
    """The C step gathers and refines only a cable block's own and the border's columns: the check
    behind that accepts the exported order and refuses one where a cable's unknown is put in
    another cable's block."""
    from cdpm_nlp.export.linalg import check_arrowhead

    b = scan.bake(csb.robot, csb.inverse, objective, 1.1, (), (0.8, -1.2))
    ev = scan.eval_function(b, "ev")
    order, block = b.block()
    check_arrowhead(ev, order, block, b.nx, b.n)
    wrong = list(block)
    wrong[order.index(b.n)] = 1  # cable 1's V (variable n) labelled as cable 2's
    with pytest.raises(RuntimeError, match="block-arrowhead"):
        check_arrowhead(ev, order, wrong, b.nx, b.n)


def test_generated_c_needs_only_the_standard_library(csb):
    ex = export.build_export(csb, start=(0.8, -1.2))
    c, h = ex.files[f"{ex.prefix}.c"], ex.files[f"{ex.prefix}.h"]
    assert set(export.includes(c)) <= set(export.ALLOWED_INCLUDES) | {f"{ex.prefix}.h"}
    assert export.includes(h) == []
    assert "casadi.h" not in c and "#pragma" not in c
    assert f"int {ex.prefix}_step(const double target[2], {ex.prefix}_state *state" in h


def test_export_command_writes_the_files_and_checks_its_input(tmp_path, capsys):
    sc = CSB
    out = tmp_path / "c"
    assert main(["export", sc, "--out", str(out), "--objective", "tension", "--iterations", "3",
                 "--start", "0.8", "-1.2", "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["README.txt", "cdpm_csb.c", "cdpm_csb.h"]
    h = (out / "cdpm_csb.h").read_text()
    assert "#define CDPM_CSB_ITERATIONS 3" in h and "sum of (T_i / M g)^2" in h
    readme = (out / "README.txt").read_text()
    assert "cdpm_csb_step(target, &s, L0, t_end, t_anchor)" in readme
    capsys.readouterr()
    for argv, needle in [(["--out", str(out / "README.txt")], "--out"),
                         (["--out", str(tmp_path / "v"), "--start", "0.5", "-1.0"], "vertical"),
                         (["--out", str(tmp_path / "u"), "--start", "0.3", "0.5"], "--start"),
                         (["--out", str(tmp_path / "k"), "--iterations", "0"], "--iterations"),
                         ([], "--out")]:
        assert main(["export", sc, *argv, "--quiet"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and needle in err, err
    assert not (tmp_path / "v").exists() and not (tmp_path / "u").exists() and not (tmp_path / "k").exists()


# --------------------------------------------------------------------------- compiled
@needs_cc
def test_c_step_agrees_with_the_python_warm_chain(csb, csb_sum):
    rows = csb_sum.run(PATH[1:])
    py = _chain(csb, PATH, "sum")
    assert [r["status"] for r in rows] == [0] * len(rows)
    assert max(r["iterations"] for r in rows) <= 3
    for r, res in zip(rows, py):
        assert res.reached and res.method == "newton"
        assert np.max(np.abs(r["L0"] - res.raw[2])) <= 1e-9
        np.testing.assert_allclose(r["t_end"], [c.tension_end for c in res.cables], rtol=1e-9)
        np.testing.assert_allclose(r["t_anchor"], [c.tension_anchor for c in res.cables], rtol=1e-9)
    np.testing.assert_allclose(rows[-1]["state_target"], PATH[-1], rtol=0, atol=0)


@needs_cc
def test_outside_the_domain_is_status_3_and_leaves_the_state(csb_sum):
    rows = csb_sum.run([PATH[1], (1.3, -1.2), (math.nan, -1.0), (0.5, -1.2), PATH[2]])
    assert [r["status"] for r in rows] == [0, 3, 3, 3, 0]  # across anchor 3's vertical, NaN, on anchor 2's
    for r in rows[1:4]:
        np.testing.assert_array_equal(r["state_target"], PATH[1])
        np.testing.assert_array_equal(r["state_L0"], rows[0]["state_L0"])


@needs_cc
@pytest.mark.parametrize("where", ["README.txt", "README.md"])
def test_the_readme_example_compiles_and_runs(csb_sum, where):
    """The minimal example of the export's README.txt and of the project's README, as written,
    with the export: 100 certified steps."""
    if where == "README.txt":
        text = csb_sum.ex.files["README.txt"]
        body = textwrap.dedent(text.split("Minimal example (main.c):", 1)[1].split("\nDomain:", 1)[0])
    else:
        text = (SCENARIOS.parent / "README.md").read_text()
        section = text.split("## C code for the controller", 1)[1]
        body = section.split("```c\n", 1)[1].split("```", 1)[0]
    exe = csb_sum.link(f"example_{where.replace('.', '_')}", body)
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=HANG_GUARD_S)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert len(lines) == 100 and all(len(line.split()) == csb_sum.n for line in lines)


@needs_cc
@pytest.mark.parametrize("objective", ["max"])  # 'tension': its KKT pieces are compared above
def test_c_step_agrees_for_the_other_objectives(csb, objective, tmp_path):
    c = Compiled(export.build_export(csb, objective=objective, start=PATH[0]), tmp_path)
    pts = PATH[:60]
    rows = c.run(pts[1:])
    py = _chain(csb, pts, objective)
    assert [r["status"] for r in rows] == [0] * len(rows)
    for r, res in zip(rows, py):
        assert np.max(np.abs(r["L0"] - res.raw[2])) <= 1e-9


@needs_cc
def test_active_set_change_is_status_1(csb, tmp_path):
    """With Lambda_max = 1 the sag bound becomes active on the way to x = 0.6: the C step reports it
    (status 1) at the first target where the Python answer has the bound active, and keeps its state;
    loaded with the Python answer there (the fallback), it follows the new active set (a length at
    its upper bound, moving with the chord) until the next change."""
    pts = np.column_stack([np.linspace(0.8, 0.6, 101), np.full(101, -1.2)])  # 2 mm steps
    c = Compiled(export.build_export(csb, objective="sum", start=pts[0], lambda_max=1.0), tmp_path)
    rows = c.run(pts[1:])
    status = [r["status"] for r in rows]
    assert 1 in status
    k = status.index(1)
    py = _chain(csb, pts[:k + 6], "sum", lambda_max=1.0)
    assert set(status[:k]) == {0} and k > 5
    assert not any("lambda_max" in a for res in py[:k] for a in res.active)
    assert any("Lambda at lambda_max" in a for a in py[k].active)
    for r, res in zip(rows[:k], py[:k]):
        assert np.max(np.abs(r["L0"] - res.raw[2])) <= 1e-9
    np.testing.assert_array_equal(rows[k]["state_target"], pts[k])  # the last certified target
    st = export.state_of(py[k])
    assert st["x_at"].max() == 1 and st["has_prev"] == 1  # a length at Lambda_max
    after = c.run([st, *pts[k + 2:k + 6]])
    same = [res.active == py[k].active for res in py[k + 1:k + 5]]
    assert same[0]
    for r, res, ok in zip(after, py[k + 1:], same):
        if not ok:  # the next change (another cable's length reaches its bound)
            assert r["status"] == 1
            break
        assert r["status"] == 0 and np.max(np.abs(r["L0"] - res.raw[2])) <= 1e-9


@needs_cc
def test_active_tension_caps_and_the_hull(tmp_path):
    """Inside the anchors' hull the default tension caps hold the 'sum' optimum (active rows at their
    upper bound): followed exactly while the same caps hold; where others take over (Python's active
    set changes) the step says so, at that sample; leaving the hull is outside the exported domain."""
    sc = _frame()
    pts = _arc((1.0, -1.0), 0.2, 0.6, 1.4, 101)  # the same two caps active all along
    back = _arc((1.0, -1.0), 0.2, 0.6, 0.0, 61)  # from the same start: other caps take over near angle 0
    ex = export.build_export(sc, objective="sum", start=pts[0])
    assert (ex.state["g_at"] > 0).sum() == 2  # two caps active at the start
    c = Compiled(ex, tmp_path)
    rows = c.run(list(pts[1:]) + [(1.0, 0.5), None] + list(back[1:]))
    py, pyb = _chain(sc, pts, "sum"), _chain(sc, back, "sum")
    assert [r["status"] for r in rows[:len(pts)]] == [0] * (len(pts) - 1) + [3]
    for r, res in zip(rows, py):
        assert sum("cap" in a for a in res.active) == 2
        assert np.max(np.abs(r["L0"] - res.raw[2])) <= 1e-9
    rb, first = rows[len(pts):], py[0].active
    k = next(i for i, res in enumerate(pyb) if res.active != first)  # Python's first change
    assert k > 10
    assert [r["status"] for r in rb[:k]] == [0] * k and rb[k]["status"] == 1
    for r, res in zip(rb[:k], pyb[:k]):
        assert np.max(np.abs(r["L0"] - res.raw[2])) <= 1e-9
