"""Compiled functions (jit.py): same numbers as CasADi's virtual machine, disk cache reused, and a
clean fallback to the uncompiled function when compilation is off or fails."""
import numpy as np
import pytest

from cdpm_nlp import DirectSolver, InverseSolver, jit, lengths_from_trial
from cdpm_nlp.direct.paper_nlp import _oracle, _state
from cdpm_nlp.compiled.fastcall import Packed
from cdpm_nlp.inverse.scan import build_nlp

pytestmark = pytest.mark.skipif(not jit.enabled(), reason="no C compiler (or CDPM_NLP_JIT=0)")


@pytest.mark.parametrize("packed", [lambda: _oracle(3)[1], lambda: _state(4), lambda: build_nlp(4, "max").kkt],
                         ids=["dk_step", "cable_states", "ik_kkt"])
def test_compiled_equals_virtual_machine(packed):
    fn, shapes = packed()
    vm, cc = Packed(fn, shapes, compile=False), Packed(fn, shapes)
    assert cc.function is not fn  # really compiled
    rng = np.random.default_rng(7)
    for _ in range(20):
        x = rng.uniform(0.1, 2.0, fn.nnz_in(0)) * rng.choice([-1.0, 1.0], fn.nnz_in(0))
        for a, b in zip(vm(x), cc(x)):
            np.testing.assert_allclose(b, a, rtol=1e-14, atol=1e-300)


def test_solvers_agree_with_and_without_compilation(csa, monkeypatch):
    r = csa.robot
    t = (0.7, -1.2)
    L0 = lengths_from_trial(r, t, 1.02)
    a = DirectSolver(r).solve(L0, trial=t)
    ia = InverseSolver(r).solve(t)
    monkeypatch.setenv("CDPM_NLP_JIT", "0")
    b = DirectSolver(r).solve(L0, trial=t)
    ib = InverseSolver(r).solve(t)
    assert a.solved and b.solved and ia.reached and ib.reached
    assert np.hypot(*(a.position - b.position)) <= 1e-12
    np.testing.assert_allclose(ia.aspect_ratios, ib.aspect_ratios, rtol=1e-10)


def _tiny_function(tag: float):
    import casadi as ca
    x = ca.SX.sym("x", 2)
    return ca.Function(f"jit_probe_{str(tag).replace('.', '_')}", [x], [ca.sin(x) * tag])


def test_cache_reused_across_processes(tmp_path, monkeypatch):
    monkeypatch.setenv("CDPM_NLP_CACHE", str(tmp_path))
    fn = _tiny_function(1.5)
    before = dict(jit._stats)
    out = jit.compiled(fn)
    assert out is not fn and jit._stats["compiled"] == before["compiled"] + 1
    libs = list(tmp_path.glob("jit_probe_1_5_*.so"))
    assert len(libs) == 1 and not list(tmp_path.glob(".build-*"))  # no temporary left behind
    np.testing.assert_allclose(np.asarray(out([0.3, 1.0])).ravel(), 1.5 * np.sin([0.3, 1.0]), rtol=1e-15)
    jit._memo.clear()  # as a new process would: the library is loaded, not compiled again
    again = jit.compiled(fn)
    assert again is not fn and jit._stats["compiled"] == before["compiled"] + 1


@pytest.mark.parametrize("env", [{"CDPM_NLP_JIT": "0"}, {"CDPM_NLP_CC": "/bin/false"},
                                 {"CDPM_NLP_CC": "no-such-compiler-xyz"}], ids=["off", "failing", "missing"])
def test_falls_back_to_the_uncompiled_function(tmp_path, monkeypatch, env):
    monkeypatch.setenv("CDPM_NLP_CACHE", str(tmp_path))
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    fn = _tiny_function(2.5)
    assert jit.compiled(fn) is fn
    assert not list(tmp_path.glob("*.so"))
    jit._memo.pop((id(fn), False), None)
