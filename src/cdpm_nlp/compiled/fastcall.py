"""Calling small CasADi functions from NumPy without per-call conversions.

A CasADi call converts every NumPy input to a DM and every output back (tens of microseconds for
the few-microsecond functions of this package). ``Packed`` concatenates the inputs into one dense
vector and the outputs into another, and evaluates through preallocated buffers
(``Function.buffer``): one copy in, one copy out. Instances are not thread-safe; each solver owns its
own. Functions are compiled to C on first use (``compiled.jit.compiled``) unless that is switched off.
"""
from __future__ import annotations

import threading

import casadi as ca
import numpy as np

from cdpm_nlp.compiled import jit

_MAPS: dict = {}


def pack(name: str, inputs: list, outputs: list) -> tuple[ca.Function, list[tuple[int, ...]]]:
    """A function of the concatenated inputs returning the concatenated dense outputs, and the
    output shapes (column-major, as CasADi stores them)."""
    z = [ca.SX.sym(f"z{k}", *x.shape) for k, x in enumerate(inputs)]
    f = ca.Function(f"{name}_inner", inputs, outputs)
    res = f(*z)
    res = list(res) if isinstance(res, (list, tuple)) else [res]
    flat_in = ca.vertcat(*[ca.vec(v) for v in z])
    flat_out = ca.vertcat(*[ca.vec(ca.densify(r)) for r in res])
    return ca.Function(name, [flat_in], [flat_out]), [tuple(r.shape) for r in res]


class Packed:
    """Evaluate a ``pack``-ed function through its own buffers; ``__call__(*inputs)`` returns the
    outputs as arrays (vectors 1-D, matrices 2-D)."""

    def __init__(self, function: ca.Function, shapes: list[tuple[int, ...]], *, compile: bool = True,
                 quick: bool = False) -> None:
        self.function = jit.compiled(function, quick) if compile else function
        self.shapes = shapes
        function = self.function
        self._in = np.zeros(function.nnz_in(0))
        self._out = np.zeros(function.nnz_out(0))
        self._buf, self._trigger = function.buffer()
        self._buf.set_arg(0, memoryview(self._in))
        self._buf.set_res(0, memoryview(self._out))
        self._slices = []
        k = 0
        for shape in shapes:
            size = int(np.prod(shape))
            self._slices.append((k, k + size, shape))
            k += size
        self._view_list = self._views()

    @classmethod
    def build(cls, name: str, inputs: list, outputs: list, *, compile: bool = True) -> "Packed":
        return cls(*pack(name, inputs, outputs), compile=compile)

    def __call__(self, *args) -> list[np.ndarray]:
        k = 0
        for a in args:
            a = np.asarray(a, dtype=float).ravel(order="F")
            self._in[k:k + a.size] = a
            k += a.size
        self._trigger()
        return self._outputs()

    def _outputs(self) -> list[np.ndarray]:
        return [self._out[a:b].reshape(shape, order="F").copy() if len(shape) == 2 and shape[1] > 1
                else self._out[a:b].copy() for a, b, shape in self._slices]

    def _views(self) -> list[np.ndarray]:
        return [self._out[a:b].reshape(shape, order="F") if len(shape) == 2 and shape[1] > 1
                else self._out[a:b] for a, b, shape in self._slices]

    def bind(self, *tail, copy: bool = True):
        """A function of the first input alone, with the remaining inputs fixed to ``tail`` (copied
        into the buffer once): for loops that vary one input, like Newton iterations. With
        ``copy=False`` it returns views of the output buffer, overwritten by the next call."""
        flat = [np.asarray(a, dtype=float).ravel(order="F") for a in tail]
        k0 = self._in.size - sum(a.size for a in flat)
        k = k0
        for a in flat:
            self._in[k:k + a.size] = a
            k += a.size
        inp, trigger, views = self._in, self._trigger, self._view_list

        def call(u):
            inp[:k0] = u
            trigger()
            return self._outputs() if copy else views

        return call


class Mapped:
    """``fn.map(K)`` called through buffers (``compiled.fastcall``'s way: no DM conversions): the columns
    of its input and output are the samples."""

    def __init__(self, fn: ca.Function, K: int) -> None:
        self.function = fn.map(K)
        self.nin, self.nout = fn.nnz_in(0), fn.nnz_out(0)
        self._in = np.zeros((self.nin, K), order="F")
        self._out = np.zeros((self.nout, K), order="F")
        self._buf, self._trigger = self.function.buffer()
        self._buf.set_arg(0, memoryview(self._in.reshape(-1, order="F")))
        self._buf.set_res(0, memoryview(self._out.reshape(-1, order="F")))

    def __call__(self, Z: np.ndarray) -> np.ndarray:
        self._in[:] = Z
        self._trigger()
        return self._out.copy(order="F")


def mapped(fn: ca.Function, K: int) -> Mapped:
    """``Mapped(fn, K)``, memoised per function, K and thread (not thread-safe: its buffers)."""
    key = (fn.name(), id(fn), K, threading.get_ident())
    m = _MAPS.get(key)
    if m is None:
        if len(_MAPS) > 64:
            _MAPS.clear()
        m = _MAPS[key] = Mapped(fn, K)
    return m
