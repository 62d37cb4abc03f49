"""A thin, fast OSQP handle for problems set up once and solved every control tick.

``osqp.OSQP.solve()`` copies some twenty info fields into a ``SimpleNamespace`` and
``update()`` looks constants up through ``importlib`` on every call: about 35 us of the
~90 us an ACC tick costs on the target machine. This wrapper does setup and settings through
the public API and calls the bound solver object (``OSQP._solver``, osqp >= 1.0) for the
per-tick ``update_data_vec`` / ``solve``; when that object is missing (another osqp
version) it falls back to the public API, so behaviour never depends on the shortcut.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import osqp
import scipy.sparse as sp

OSQP_INFTY = 1.0e30  # OSQP treats |bound| >= 1e30 as infinite

__all__ = ["OSQP_INFTY", "QpSolution", "QpSolver"]


@dataclass(frozen=True)
class QpSolution:
    """One solve: OSQP status value, iterations, objective, primal and dual solution."""

    status_val: int
    iterations: int
    objective: float
    x: np.ndarray
    y: np.ndarray


class QpSolver:
    """OSQP set up once; vectors (and P's values, same sparsity) updated in place."""

    def __init__(
        self,
        P: sp.csc_matrix,
        q: np.ndarray,
        A: sp.csc_matrix,
        lower: np.ndarray,
        upper: np.ndarray,
        **settings: object,
    ) -> None:
        self._osqp = osqp.OSQP()
        self._osqp.setup(
            P,
            q,
            A,
            np.clip(lower, -OSQP_INFTY, OSQP_INFTY),
            np.clip(upper, -OSQP_INFTY, OSQP_INFTY),
            **settings,
        )
        core = getattr(self._osqp, "_solver", None)
        has_core = all(
            hasattr(core, name) for name in ("update_data_vec", "solve", "info", "solution")
        )
        self._core = core if has_core else None
        self._fallback_y = np.zeros(0)  # last dual solution on the public-API path
        self.n = int(self._osqp.n)
        self.m = int(self._osqp.m)

    def update_vectors(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        """Replace q, l, u; bounds must already lie within +-OSQP_INFTY."""
        if self._core is not None:
            self._core.update_data_vec(q, lower, upper)  # positional: ~1 us less than keywords
        else:
            self._osqp.update(q=q, l=lower, u=upper)

    def update_P_values(self, P_values: np.ndarray) -> None:
        """New values for P's stored (upper-triangular) entries, same sparsity."""
        self._osqp.update(Px=P_values)

    def update_settings(self, **settings: object) -> None:
        self._osqp.update_settings(**settings)

    def warm_start(self, x: np.ndarray, y: np.ndarray) -> None:
        if self._core is not None:
            self._core.warm_start(x, y)
        else:
            self._osqp.warm_start(x=x, y=y)

    def solve_raw(self) -> tuple[int, int, float, np.ndarray]:
        """Solve; (status value, iterations, objective, primal solution), no dual copy: the
        per-tick path (a tuple, not a dataclass; :meth:`dual` reads y when it is needed)."""
        core = self._core
        if core is not None:
            core.solve()
            info = core.info
            return info.status_val, info.iter, info.obj_val, core.solution.x
        res = self._osqp.solve(raise_error=False)
        self._fallback_y = np.array(res.y)
        return (
            int(res.info.status_val), int(res.info.iter), float(res.info.obj_val),
            np.array(res.x),
        )

    def dual(self) -> np.ndarray:
        """The dual solution of the last solve (a copy: the bound object returns a new array)."""
        if self._core is not None:
            return self._core.solution.y
        return self._fallback_y.copy()

    def solve(self) -> QpSolution:
        """Solve; status, iterations, objective, primal and dual solution."""
        status_val, iterations, objective, x = self.solve_raw()
        return QpSolution(int(status_val), int(iterations), float(objective), x, self.dual())
