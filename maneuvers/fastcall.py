"""Calling a CasADi Function on numpy arrays without per-call conversions.

``Function.__call__`` converts every numpy input to a ``DM`` and every output back, element
by element through SWIG: about 0.1 us per number, 0.7-0.9 ms per lane-change solve (eight
inputs and six outputs of 150-600 numbers), a fifth of a warm tick. ``Function.buffer()``
instead evaluates on memory it is pointed at once: here, numpy arrays allocated when the
wrapper is built, which each call fills in place (``np.copyto``) and whose outputs it reads.

The outputs returned are views of the wrapper's buffers, overwritten by the next call: copy
what must outlive it (matrix outputs come as their column-major nonzeros, flat). Not
thread-safe: one buffer set per wrapper, and CasADi releases the GIL while it evaluates, so two
threads calling one wrapper read each other's results; the lane-change planner serialises its
solves with a lock.
"""

from __future__ import annotations

from collections.abc import Mapping

import casadi as ca
import numpy as np

__all__ = ["BufferedFunction"]


class BufferedFunction:
    """A CasADi Function evaluated in preallocated numpy buffers (dense column inputs)."""

    def __init__(self, fn: ca.Function, sparse_inputs: bool = False,
                 fresh_memory: bool = False) -> None:
        """sparse_inputs: accept sparse inputs, given as their nonzeros in CasADi's
        column-major (CSC) order (a QP solver's Hessian and constraint matrix).
        fresh_memory: evaluate in a new CasADi buffer (fresh work memory) on every call.
        CasADi's HPIPM interface (3.7) depends on work memory that a reused buffer carries
        over from the previous call: a reused buffer gave other QP solutions than a fresh one
        on the same inputs (off by up to 0.07 m after three RTI ticks, each with a "success"
        status), while a new buffer per call reproduces ``Function.__call__`` exactly."""
        self._fresh = fresh_memory
        self.function = fn
        self.names_in = [fn.name_in(i) for i in range(fn.n_in())]
        self.names_out = [fn.name_out(i) for i in range(fn.n_out())]
        self._index_in = {name: i for i, name in enumerate(self.names_in)}
        self._ins = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self._outs = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        self._defaults = [float(fn.default_in(i)) for i in range(fn.n_in())]
        for i in range(fn.n_in()):
            if not sparse_inputs and not fn.sparsity_in(i).is_dense():
                raise ValueError(f"BufferedFunction: input {self.names_in[i]!r} is not dense")
        self._attach()

    def _attach(self) -> None:
        """A CasADi buffer pointed at the numpy arrays."""
        self._buffer, self._eval = self.function.buffer()
        for i, arr in enumerate(self._ins):
            self._buffer.set_arg(i, memoryview(arr))
        for i, arr in enumerate(self._outs):
            self._buffer.set_res(i, memoryview(arr))

    def __call__(self, inputs: Mapping[str, np.ndarray | float]) -> dict[str, np.ndarray]:
        """Evaluate; an input not given takes the Function's default (``default_in``: zero
        for nlpsol's x0 and multipliers, -inf/+inf for its bounds). Raises KeyError for a
        name the Function does not have."""
        given = set()
        for name, value in inputs.items():
            i = self._index_in[name]
            np.copyto(self._ins[i], np.ravel(value, order="F"))  # CasADi is column-major
            given.add(i)
        for i, arr in enumerate(self._ins):
            if i not in given:
                arr.fill(self._defaults[i])
        if self._fresh:
            self._attach()
        self._eval()
        return dict(zip(self.names_out, self._outs, strict=True))

    def stats(self) -> dict:
        """The statistics of the last evaluation (``Function.stats`` of the buffer's memory)."""
        return self._buffer.stats()
