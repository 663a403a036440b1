"""Small QPs whose structure is fixed and whose numbers change: the contact-force problems.

``min 1/2 x^T P x + c^T x  s.t.  lower <= A x <= upper`` where ``P`` is constant and ``A`` stacks
rows that change every call (a dense block: dynamics rows that depend on q) over rows that do not
(friction pyramids, grasp bounds).

Two back ends, chosen by name:

* ``"osqp"`` (default): OSQP's own API, set up once per stance and then ``update``d with the new
  numbers, warm-started and polished. Measured here this is ~10x faster than going through
  ``qpsolvers.solve_qp(..., solver="osqp")``, which converts to sparse and sets OSQP up on every
  call (see DESIGN.md).
* ``"daqp"``: DAQP's own dense API (a dual active-set method, exact on these small problems).
  Cold-started: warm-starting from the previous active set was measured slower here.
* any other name: a solver known to ``qpsolvers`` (``"proxqp"``, ``"quadprog"``...), called
  through ``qpsolvers.solve_qp`` on the dense problem.

After a solve, :attr:`StructuredQP.duals` holds the constraint multipliers (DAQP's ``info["lam"]``,
OSQP's ``y``: positive where an upper bound binds, negative where a lower one does; None through
qpsolvers), one per row of ``[dynamic rows; static rows]``.
"""

from __future__ import annotations

import numpy as np
import qpsolvers
import scipy.sparse as sp

from natmo.errors import ConfigError, InfeasibleError

__all__ = ["StructuredQP", "available_solvers"]

_INF = 1e20  # OSQP's infinity


def available_solvers() -> list[str]:
    """Names accepted as ``solver``: ``"osqp"`` plus the installed qpsolvers back ends."""
    return sorted(set(["osqp"] + list(qpsolvers.available_solvers)))


class StructuredQP:
    """A QP with constant cost Hessian and a dense block of changing constraint rows.

    Args:
        hessian: Constant ``P`` (n, n), positive semidefinite.
        static_rows: Constant constraint rows ``C`` (m_s, n).
        static_lower, static_upper: Their bounds (m_s,).
        n_dynamic: Number of dense constraint rows given at each :meth:`solve`.
        n_equality: How many of the first dynamic rows are equalities (lower == upper).
        solver: ``"osqp"`` or a qpsolvers name.
        eps: Absolute/relative tolerance for OSQP.

    Raises:
        ConfigError: Unknown solver name.
    """

    def __init__(
        self,
        hessian,
        static_rows,
        static_lower,
        static_upper,
        *,
        n_dynamic: int,
        n_equality: int = 0,
        solver: str = "osqp",
        eps: float = 1e-8,
    ):
        if solver not in available_solvers():
            raise ConfigError(f"unknown QP solver {solver!r}; available: {available_solvers()}")
        self.solver = solver
        self.n = hessian.shape[0]
        self.n_dynamic = n_dynamic
        self._P = np.asarray(hessian, dtype=float)
        self._C = np.asarray(static_rows, dtype=float)
        self._cl = np.asarray(static_lower, dtype=float)
        self._cu = np.asarray(static_upper, dtype=float)
        self._osqp = None
        self._eps = eps
        self._sense = np.zeros(n_dynamic + len(self._cl), dtype=np.int32)
        self._sense[:n_equality] = 5  # DAQP: equality constraint
        self._daqp_a = None
        self.duals: np.ndarray | None = None  # the last solve's multipliers (DAQP, OSQP), rows as in A
        if solver == "osqp":
            self._setup_osqp()

    def _setup_osqp(self) -> None:
        import osqp

        n, nd = self.n, self.n_dynamic
        # Pattern: the dynamic block is fully dense (ones as placeholders so no entry is dropped).
        pattern = np.vstack([np.ones((nd, n)), self._C])
        static_mask = np.vstack([np.zeros((nd, n), bool), self._C != 0])
        dyn_mask = np.vstack([np.ones((nd, n), bool), np.zeros_like(self._C, dtype=bool)])
        a = sp.csc_matrix(pattern * (dyn_mask | static_mask))
        a.sort_indices()
        # CSC data order: column-major. Locate the dynamic entries, in row-major order of the block.
        rows = np.repeat(np.arange(n), np.diff(a.indptr))  # column of each data entry
        is_dyn = a.indices < nd
        cols_of_dyn = rows[is_dyn]
        rows_of_dyn = a.indices[is_dyn]
        self._dyn_pos = np.flatnonzero(is_dyn)
        self._dyn_src = rows_of_dyn * n + cols_of_dyn  # index into block.ravel() (row-major)
        self._a_data = a.data.copy()
        self._a_data[~is_dyn] = self._C[a.indices[~is_dyn] - nd, rows[~is_dyn]]
        a.data = self._a_data.copy()
        p = sp.triu(sp.csc_matrix(self._P), format="csc")
        solver = osqp.OSQP()
        solver.setup(
            P=p,
            q=np.zeros(n),
            A=a,
            l=np.concatenate([np.zeros(nd), np.maximum(self._cl, -_INF)]),
            u=np.concatenate([np.zeros(nd), np.minimum(self._cu, _INF)]),
            eps_abs=self._eps,
            eps_rel=self._eps,
            polishing=True,
            verbose=False,
            max_iter=20000,
            warm_starting=True,
            adaptive_rho=True,
        )
        self._osqp = solver

    def solve(self, dyn_rows: np.ndarray, dyn_lower: np.ndarray, dyn_upper: np.ndarray, cost: np.ndarray) -> np.ndarray:
        """Solve with the given dense rows, their bounds and the linear cost ``c``.

        Returns:
            The minimizer ``x`` (n,).

        Raises:
            InfeasibleError: The solver reports the problem infeasible or fails.
        """
        if self._osqp is not None:
            data = self._a_data.copy()
            data[self._dyn_pos] = dyn_rows.ravel()[self._dyn_src]
            l = np.concatenate([dyn_lower, np.maximum(self._cl, -_INF)])  # noqa: E741
            u = np.concatenate([dyn_upper, np.minimum(self._cu, _INF)])
            self._osqp.update(q=cost, l=l, u=u, Ax=data)
            res = self._osqp.solve(raise_error=False)
            status = res.info.status
            if status not in ("solved", "solved inaccurate") or res.x is None or not np.all(np.isfinite(res.x)):
                raise InfeasibleError(f"contact-force QP: OSQP status {status!r}")
            self.duals = None if res.y is None else np.array(res.y, dtype=float)
            return np.asarray(res.x, dtype=float)
        if self.solver == "daqp":
            return self._solve_daqp(dyn_rows, dyn_lower, dyn_upper, cost)
        return self._solve_qpsolvers(dyn_rows, dyn_lower, dyn_upper, cost)

    def solve_relaxed(self, dyn_rows, dyn_lower, dyn_upper, cost, *, static_lower_shift: np.ndarray) -> np.ndarray:
        """:meth:`solve` with the static rows' lower bounds moved by ``static_lower_shift`` (this call only)."""
        cl = self._cl
        self._cl, self._daqp_a = cl + static_lower_shift, None  # the DAQP buffers are rebuilt
        try:
            return self.solve(dyn_rows, dyn_lower, dyn_upper, cost)
        finally:
            self._cl, self._daqp_a = cl, None

    def _solve_daqp(self, dyn_rows, dyn_lower, dyn_upper, cost) -> np.ndarray:
        import daqp

        nd = self.n_dynamic
        if self._daqp_a is None:  # buffers: the static rows are written once
            self._daqp_a = np.vstack([np.zeros((nd, self.n)), self._C])
            self._daqp_lo = np.concatenate([np.zeros(nd), np.maximum(self._cl, -_INF)])
            self._daqp_hi = np.concatenate([np.zeros(nd), np.minimum(self._cu, _INF)])
        a, lo, hi = self._daqp_a, self._daqp_lo, self._daqp_hi
        a[:nd] = dyn_rows
        np.maximum(dyn_lower, -_INF, out=lo[:nd])
        np.minimum(dyn_upper, _INF, out=hi[:nd])
        x, _, flag, info = daqp.solve(self._P, cost, a, hi, lo, self._sense)
        if flag < 1 or not np.isfinite(x).all():
            raise InfeasibleError(f"contact-force QP: DAQP exit flag {flag}")
        self.duals = info["lam"]
        return np.asarray(x, dtype=float)

    def _solve_qpsolvers(self, dyn_rows, dyn_lower, dyn_upper, cost) -> np.ndarray:
        a = np.vstack([dyn_rows, self._C])
        lo = np.concatenate([dyn_lower, self._cl])
        hi = np.concatenate([dyn_upper, self._cu])
        eq = np.isfinite(lo) & np.isfinite(hi) & (np.abs(hi - lo) < 1e-12)
        up = ~eq & np.isfinite(hi)
        dn = ~eq & np.isfinite(lo)
        g = np.vstack([a[up], -a[dn]])
        h = np.concatenate([hi[up], -lo[dn]])
        x = qpsolvers.solve_qp(
            self._P,
            cost,
            G=g if len(h) else None,
            h=h if len(h) else None,
            A=a[eq] if eq.any() else None,
            b=lo[eq] if eq.any() else None,
            solver=self.solver,
        )
        if x is None or not np.all(np.isfinite(x)):
            raise InfeasibleError(f"contact-force QP: {self.solver} found no solution")
        return np.asarray(x, dtype=float)
